"""The .glb layout of dreamwalker scene files, shared by ``gltf_export`` and ``gltf_import``."""

from __future__ import annotations

import numpy as np

# --------------------------------------------------------------------------------------------
# What ``export_glb`` writes (format version 1), one node, one mesh, one non-indexed primitive:
#   POSITION    FLOAT VEC3, 3 unshared vertices per face, float32 metres, Habitat frame (y up).
#   COLOR_0     UNSIGNED_BYTE normalized VEC4, the face colour in *linear* RGB (what glTF viewers
#               expect), alpha 255.
#   _SEMANTIC   SHORT SCALAR, the face's semantic id on each of its 3 vertices.
#   _MATERIAL   UNSIGNED_BYTE SCALAR, the face's Material id; interleaved with _SEMANTIC in one
#               4-byte-stride buffer view (glTF wants vertex attributes 4-byte aligned).
# and, named from ``asset.extras["dreamwalker"]`` (the marker telling our loader the file is
# ours), accessors that make the round trip exact:
#   face_color      UNSIGNED_BYTE VEC3 per face, the sRGB colour (linear bytes do not invert).
#   faces           UNSIGNED_INT SCALAR, 3 per face, the original vertex index of each POSITION;
#                   left out when the mesh's vertices are already unshared and in face order.
#   loose_vertices  FLOAT VEC3, vertices no face uses, in index order; left out when none.
# --------------------------------------------------------------------------------------------

FORMAT_NAME = "dreamwalker-scene-mesh"
FORMAT_VERSION = 1

GLB_MAGIC = b"glTF"
CHUNK_JSON = 0x4E4F534A
CHUNK_BIN = 0x004E4942
COMPONENT_DTYPES = {
    5120: np.dtype("<i1"),
    5121: np.dtype("<u1"),
    5122: np.dtype("<i2"),
    5123: np.dtype("<u2"),
    5125: np.dtype("<u4"),
    5126: np.dtype("<f4"),
}
