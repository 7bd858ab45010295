"""``write_episode_report``: the interpretability page of one Dreamwalker episode (tree per
decision, images beside the page, rebuilt trajectory equal to the recorded one, a header table
of the settings that differ from the preset, panoramas without black bands, a keyed map), that
it loads in a browser, and its errors."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote
from xml.etree import ElementTree

import numpy as np
import pytest
from PIL import Image

from dreamwalker.evaluation.episode_run import run_episode
from dreamwalker.evaluation.results_file import load_results
from dreamwalker.evaluation.run_identity import EpisodeSelection
from dreamwalker.evaluation.session import EvalRequest, eval_config, evaluate, load_run
from dreamwalker.execution import ExecutionConfig
from dreamwalker.visualization.episode_report import report_trees, write_episode_report
from dreamwalker.visualization.report_page import preset_differences
from dreamwalker.world.topdown import EXTRA_PATH_COLORS, GOAL_COLOR, PATH_COLOR, START_COLOR

TORCH_THREADS = 1
"""One torch thread for the whole module (``conftest.module_torch_threads``)."""

CHROMIUM = Path("/usr/bin/chromium")


def make_run(data: Path, out: Path, agent: str) -> Path:
    config = eval_config("test", {"agent.search.iterations": 4, "agent.search.horizon": 2})
    request = EvalRequest(data, "val_unseen", agent, out, config, EpisodeSelection(count=1))
    evaluate(request, ExecutionConfig(progress=False))
    return out


@pytest.fixture(scope="module")
def dreamwalker_run(tiny_benchmark, tmp_path_factory) -> Path:
    return make_run(tiny_benchmark, tmp_path_factory.mktemp("reports") / "run", "dreamwalker")


@pytest.fixture(scope="module")
def episode_id(dreamwalker_run) -> str:
    return str(load_results(dreamwalker_run)[0]["episode_id"])


@pytest.fixture(scope="module")
def page(dreamwalker_run, episode_id) -> Path:
    return write_episode_report(dreamwalker_run, episode_id, progress=False)


class _Tags(HTMLParser):
    """The ``src`` of every ``<img>`` and the ``data-decision`` of every tree ``<svg>``."""

    def __init__(self):
        super().__init__()
        self.images: list[str] = []
        self.trees: list[str] = []

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if tag == "img":
            self.images.append(attrs["src"])
        if tag == "svg" and "search-tree" in (attrs.get("class") or ""):
            self.trees.append(attrs["data-decision"])


def parse(path: Path) -> _Tags:
    tags = _Tags()
    tags.feed(path.read_text(encoding="utf-8"))
    return tags


def decisions_of(run: Path, episode_id: str) -> tuple[int, int]:
    """How many decisions the run's agent makes on the episode (rebuilt independently), and how
    many of them are final stops (taken without a search)."""
    setup = load_run(run)
    env = setup.make_env()
    agent = setup.build_agent(env)
    agent.keep_trees = True
    run_episode(env, agent, setup.episode(episode_id), None)
    return len(agent.records), sum(result is None for result in agent.searches)


def test_page_has_a_tree_per_decision_and_its_images_beside_it(
    page, dreamwalker_run, episode_id, tmp_path
):
    assert page == dreamwalker_run / "report" / f"episode_{episode_id}.html"
    assert page.is_file()
    tags = parse(page)
    assert tags.images, "the page shows no image"
    for src in tags.images:
        assert not src.startswith(("/", "file:")), f"{src} is not a relative path"
        assert src.startswith(f"episode_{episode_id}_files/")
        assert (page.parent / unquote(src)).is_file(), f"{src} does not exist"
    count, final = decisions_of(dreamwalker_run, episode_id)
    assert count >= 1
    # One tree per searched decision; a final stop (the last decision) is told without one.
    assert tags.trees == [str(t) for t in range(1, count - final + 1)]
    text = page.read_text(encoding="utf-8")
    assert 'data-trajectory="match"' in text
    assert text.count('class="decision"') == count - final
    assert text.count("Final stop:") == final
    # Each searched decision's tree is also a standalone SVG file beside the page.
    trees = report_trees(page)
    assert all(path.parent == page.parent / f"episode_{episode_id}_files" for path in trees)
    assert [path.name for path in trees] == [f"tree_{t}.svg" for t in tags.trees]
    for path, decision in zip(trees, tags.trees, strict=True):
        root = ElementTree.parse(path).getroot()
        assert root.tag == "{http://www.w3.org/2000/svg}svg"
        assert root.get("data-decision") == decision
    # The page moves with its folder.
    moved = tmp_path / "moved"
    shutil.copytree(page.parent, moved)
    assert all((moved / unquote(src)).is_file() for src in parse(moved / page.name).images)


def test_page_goes_where_asked_with_its_files_folder(dreamwalker_run, episode_id, tmp_path):
    out = tmp_path / "elsewhere" / "page.html"
    assert write_episode_report(dreamwalker_run, episode_id, out=out, progress=False) == out
    for src in parse(out).images:
        assert src.startswith("page_files/") and (out.parent / unquote(src)).is_file()


def test_page_says_when_the_recorded_trajectory_differs(dreamwalker_run, episode_id, tmp_path):
    copy = tmp_path / "run"
    shutil.copytree(dreamwalker_run, copy, ignore=shutil.ignore_patterns("report"))
    (row,) = load_results(copy)
    row["trajectory"][-1][0] += 1.0
    (copy / "episodes.jsonl").write_text(json.dumps(row) + "\n", encoding="utf-8")
    text = write_episode_report(copy, episode_id, progress=False).read_text(encoding="utf-8")
    assert 'data-trajectory="differs"' in text and "DIFFERS" in text


@pytest.mark.skipif(not CHROMIUM.is_file(), reason=f"{CHROMIUM} not installed (Debian chromium)")
def test_page_images_load_in_headless_chromium(page, tmp_path):
    command = [
        str(CHROMIUM), "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
        "--no-first-run", "--disable-background-networking", "--disable-component-update",
        "--disable-sync", f"--user-data-dir={tmp_path / 'profile'}", "--dump-dom",
        page.resolve().as_uri(),
    ]  # fmt: skip
    dom = subprocess.run(command, capture_output=True, text=True, timeout=90, check=True).stdout
    found = re.search(r'data-images-loaded="(\d+)/(\d+)"', dom)
    assert found, "the page's load check did not run"
    loaded, total = int(found.group(1)), int(found.group(2))
    assert total == len(parse(page).images)
    assert loaded == total, f"only {loaded} of {total} images loaded"


def test_clear_errors(tiny_benchmark, dreamwalker_run, tmp_path):
    with pytest.raises(KeyError, match="no episode 'no-such-episode'"):
        write_episode_report(dreamwalker_run, "no-such-episode", progress=False)
    with pytest.raises(FileNotFoundError, match="does not exist"):
        write_episode_report(tmp_path / "missing", "1", progress=False)
    random_run = make_run(tiny_benchmark, tmp_path / "random_run", "random")
    episode = str(load_results(random_run)[0]["episode_id"])
    with pytest.raises(ValueError, match=r"random_run.*agent is 'random'"):
        write_episode_report(random_run, episode, progress=False)


def test_report_command_errors_are_one_line(dreamwalker_run, tmp_path):
    from typer.testing import CliRunner

    from dreamwalker.cli import app

    result = CliRunner().invoke(app, ["report", str(dreamwalker_run), "no-such-episode"])
    assert result.exit_code == 2, result.output
    assert "has no episode 'no-such-episode'" in " ".join(result.output.split())
    assert "Traceback" not in result.output
    result = CliRunner().invoke(app, ["report", str(tmp_path / "nowhere"), "1"])
    assert result.exit_code == 2 and "does not exist" in result.output


def test_header_lists_exactly_the_settings_that_differ_from_the_preset(page, dreamwalker_run):
    text = page.read_text(encoding="utf-8")
    table = re.search(r'<table class="settings">.*?</table>', text)
    assert table, "no settings table in the header"
    names = re.findall(r"<tr><th>([^<]+)</th><td>", table.group(0))
    assert names == ["agent.search.horizon", "agent.search.iterations"]
    assert names == [name for name, _, _ in preset_differences(load_run(dreamwalker_run).config)]
    assert "AgentConfig" not in text and "{&#x27;" not in text and "{'" not in text


def test_report_panoramas_have_no_black_bands_and_the_map_is_keyed(page):
    files = page.parent / f"{page.stem}_files"
    panoramas = sorted(path for path in files.glob("*.png") if path.name != "map.png")
    assert panoramas, "the page shows no panorama"
    for path in panoramas:
        pixels = np.asarray(Image.open(path).convert("RGB"))
        dark = pixels.max(axis=(1, 2)) < 8
        assert not dark.any(), f"{path.name}: {int(dark.sum())} all-black rows"
    board = np.asarray(Image.open(files / "map.png").convert("RGB")).reshape(-1, 3)
    for color in (EXTRA_PATH_COLORS[0], EXTRA_PATH_COLORS[1], PATH_COLOR, START_COLOR, GOAL_COLOR):
        assert (board == color).all(axis=1).any(), f"the map has no {color}"


def test_unwritable_out_fails_in_one_line_before_the_replay(dreamwalker_run, episode_id, tmp_path):
    from typer.testing import CliRunner

    from dreamwalker.cli import app

    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    out = blocker / "page.html"
    result = CliRunner().invoke(
        app, ["report", str(dreamwalker_run), episode_id, "--out", str(out)]
    )
    assert result.exit_code == 2, result.output
    lines = [line for line in result.output.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: cannot write to output folder")
    assert "Dreamwalker (actions)" not in result.output, "the episode was replayed first"
