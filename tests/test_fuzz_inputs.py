"""Fuzzing the inputs (hypothesis): labels/regions JSON files and CLI argument vectors each end
in success or one line on stderr with exit 2, never a traceback, and touch no file outside the
place they were asked to write (inputs and the project stay as they were).

The fast suite runs a few hundred examples; `make test-slow` runs 10,000 of each."""
from __future__ import annotations

import json
import os
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from model.errors import CoartError
from model.labels import Labels
from model.names import is_valid_name
from model.regions import Template, load_default_template
from tests.project_helpers import LABELS, write_tiny_session
from tests.test_cli import coart
from tests.test_outputs import digest
from tests.test_render import take_states, write_csv

FAST, SLOW = 150, 10_000
HOSTILE_TEXT = ["", " ", "\n", "../../../../escape/CR0", "/tmp/abs", "CR0", "CR5", "smile", "apex",
                "positive", "x" * 70, "nul", ".hidden", "a\x00b", "é", "[", "{}"]
# populate/train with a valid name would (rightly) write into the project: only invalid ones here.
INVALID_NAMES = [t for t in HOSTILE_TEXT if not is_valid_name(t)]
HOSTILE_NUMBERS = [0, 1, -1, 2 ** 31, 2 ** 63, 10 ** 7, 10 ** 40, 0.5, -0.0, 1e308, 320, 240]

json_scalars = (st.none() | st.booleans() | st.sampled_from(HOSTILE_NUMBERS)
                | st.integers(-10 ** 6, 10 ** 6) | st.floats(allow_nan=False, allow_infinity=False)
                | st.sampled_from(HOSTILE_TEXT) | st.text(max_size=12))
json_values = st.recursive(json_scalars, lambda inner: st.lists(inner, max_size=5)
                           | st.dictionaries(st.sampled_from(HOSTILE_TEXT + ["name", "muscles", "polygon",
                                                                             "start", "end", "regions"]),
                                             inner, max_size=5), max_leaves=25)


def mutated(document: object, draw) -> object:
    """`document` with a few values (anywhere in it) replaced by hostile ones."""
    if isinstance(document, dict):
        out = dict(document)
        for key in list(out):
            if draw(st.integers(0, 9)) == 0:
                out[key] = draw(json_values)
            else:
                out[key] = mutated(out[key], draw)
        if draw(st.integers(0, 19)) == 0:
            out.pop(draw(st.sampled_from(sorted(out))), None) if out else None
        return out
    if isinstance(document, list):
        out = [mutated(v, draw) for v in document]
        if out and draw(st.integers(0, 9)) == 0:
            out = out * draw(st.integers(0, 30))
        return out
    return draw(json_values) if draw(st.integers(0, 6)) == 0 else document


@st.composite
def fuzzed_documents(draw):
    kind = draw(st.sampled_from(["labels", "regions"]))
    base = LABELS if kind == "labels" else load_default_template().to_dict()
    choice = draw(st.integers(0, 9))
    if choice == 0:
        text = json.dumps(draw(json_values))
    elif choice == 1:
        text = draw(st.sampled_from(["[" * 5000 + "]" * 5000, "{" * 3000, "1" * 5000, "NaN",
                                     '{"neutral_frame": 1e999}', "\ufeff{}", "", "nul"]))
    else:
        text = json.dumps(mutated(base, draw))
    if draw(st.integers(0, 19)) == 0:      # truncated
        text = text[: draw(st.integers(0, max(0, len(text) - 1)))]
    return kind, text


def one_line_or_success(run) -> None:
    assert run.returncode in (0, 2), (run.returncode, run.stderr)
    assert "Traceback" not in run.stderr, run.stderr
    if run.returncode == 2:
        lines = [ln for ln in run.stderr.splitlines() if ln.strip()]
        assert len(lines) == 1, run.stderr


def check_document(tmp: Path, kind: str, text: str) -> None:
    path = tmp / f"{kind}.json"
    path.write_text(text, encoding="utf-8", errors="surrogatepass")
    try:
        if kind == "labels":
            labels = Labels.load(path)
            labels.validate(400, load_default_template())
        else:
            Template.load(path).union_bbox()
    except CoartError as err:
        assert "\n" not in str(err), str(err)


def run_documents(tmp: Path, n: int) -> int:
    runs = [0]

    @settings(max_examples=n, deadline=None, database=None,
              suppress_health_check=list(HealthCheck))
    @given(fuzzed_documents())
    def check(doc):
        runs[0] += 1
        check_document(tmp, *doc)
    check()
    print(f"{runs[0]} documents")
    return runs[0]


def test_fuzzed_documents_fast(tmp_path):
    run_documents(tmp_path, FAST)


@pytest.mark.slow
@pytest.mark.timeout(7200)
def test_fuzzed_documents_10000(tmp_path):
    assert run_documents(tmp_path, SLOW) >= SLOW


# ---- CLI argument vectors --------------------------------------------------------------------

@pytest.fixture(scope="module")
def sandbox(tmp_path_factory):
    """outside/ holds what must never change (the inputs, a project); out/ is where outputs go."""
    root = tmp_path_factory.mktemp("fuzzcli")
    inputs = root / "outside"
    inputs.mkdir()
    video, regions = write_tiny_session(inputs)
    (inputs / "regions.json").write_text(json.dumps(regions))
    (inputs / "labels.json").write_text(json.dumps(LABELS))
    write_csv(inputs / "take.csv", take_states(3))
    os.mkfifo(inputs / "fifo.csv")
    (inputs / "link.gif").symlink_to(inputs / "take.csv")
    run = coart("new", inputs / "p.coart", "--video", video, "--regions", inputs / "regions.json",
                "--labels", inputs / "labels.json")
    assert run.returncode == 0, run.stderr
    (root / "out").mkdir()
    return root


def snapshot(folder: Path) -> dict[str, str]:
    return {str(p.relative_to(folder)): ("dir" if p.is_dir() else "link" if p.is_symlink()
                                         else "fifo" if p.is_fifo() else digest(p))
            for p in sorted(folder.rglob("*"))}


@st.composite
def argument_vectors(draw, root: Path):
    i, o = root / "outside", root / "out"
    paths = [i / "p.coart", i / "calib.mp4", i / "take.csv", i / "fifo.csv", i / "link.gif",
             i / "p.coart" / "project.json", i / "regions.json", i / "labels.json", i,
             o / "x.gif", o / "x.mp4", o / "frames", o / "s.csv", o / "deep" / "x.gif",
             i / "take.csv" / "x.gif", "/dev/null", "", "-", "../../escape", "nan"]
    tokens = st.sampled_from([str(p) for p in paths] + HOSTILE_TEXT[:8]
                             + ["pip", "0", "-1", "inf", "1e9", "30", "--force", "--side-by-side"])
    command = draw(st.sampled_from(["analyze", "render", "render", "populate", "new", "train", "bench"]))
    argv = [command]
    if command == "render":
        argv += [str(i / "p.coart"), "--states", draw(tokens), "--character", draw(tokens),
                 "--out", draw(tokens)]
        if draw(st.booleans()):
            argv += ["--fps", draw(tokens)]
    elif command == "analyze":
        argv += [draw(tokens), draw(tokens), "--out", draw(tokens)]
    elif command == "populate":
        argv += [str(i / "p.coart"), "--character", draw(st.sampled_from(INVALID_NAMES))]
    elif command == "new":
        argv += [str(o / "n.coart"), "--video",
                 draw(tokens), "--labels", draw(tokens), "--regions", draw(tokens)]
    elif command == "train":
        argv += [str(i / "p.coart"), "--region", draw(st.sampled_from(INVALID_NAMES))]
    else:
        argv += ["--frames", draw(st.sampled_from(["0", "-1", "x", "1e3", "10000001", ""]))]
    argv += draw(st.lists(tokens, max_size=2))
    return argv


def run_argument_vectors(root: Path, n: int) -> int:
    """Runs `n` argument vectors (fewer only if hypothesis exhausts them); returns how many."""
    before = snapshot(root / "outside")
    runs = [0]

    @settings(max_examples=n, deadline=None, database=None,
              suppress_health_check=list(HealthCheck))
    @given(argument_vectors(root))
    def check(argv):
        runs[0] += 1
        one_line_or_success(coart(*argv))
        after = snapshot(root / "outside")
        assert after == before, argv
        stray = [p for p in root.iterdir() if p.name not in ("outside", "out")]
        assert not stray, (argv, stray)
    check()
    print(f"{runs[0]} argument vectors")
    return runs[0]


@pytest.mark.timeout(1800)
def test_fuzzed_argument_vectors_fast(sandbox):
    run_argument_vectors(sandbox, FAST)


@pytest.mark.slow
@pytest.mark.timeout(36000)
def test_fuzzed_argument_vectors_10000(sandbox):
    assert run_argument_vectors(sandbox, SLOW) >= SLOW
