"""One writer at a time: the project lock, the manifest-changed check, and concurrent writers
that never lose a committed result."""
from __future__ import annotations

import multiprocessing as mp
import os
import shutil
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from model import lock
from model.labels import Labels
from model.lock import ProjectLockedError
from model.project import Project
from model.regions import Template
from model.storage import ProjectConflictError
from tests.project_helpers import LABELS, write_tiny_session

ROOT = Path(__file__).resolve().parent.parent
MOUTH = ("CR5", "CR6")


@pytest.fixture(scope="module")
def base(tmp_path_factory) -> Path:
    video, regions = write_tiny_session(tmp_path_factory.mktemp("session"))
    template = Template.from_dict(regions)
    template.regions = [template.region(n) for n in MOUTH]
    path = tmp_path_factory.mktemp("base") / "p.coart"
    Project.create(path, video, labels=Labels.from_dict(LABELS), regions=template)
    return path


@pytest.fixture
def path(base, tmp_path) -> Path:
    target = tmp_path / "p.coart"
    shutil.copytree(base, target)
    return target


HOLDER = textwrap.dedent("""
    import sys, time
    from model import lock
    lock.acquire(sys.argv[1], "train")
    print("held", flush=True)
    time.sleep(120)
""")


@pytest.fixture
def held(path):
    """Another process holding the project's lock (killed at the end)."""
    proc = subprocess.Popen([sys.executable, "-c", HOLDER, str(path)], cwd=ROOT,
                            stdout=subprocess.PIPE, text=True,
                            env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert proc.stdout.readline().strip() == "held"
    yield proc
    proc.kill()
    proc.wait()


def test_a_second_writer_gets_one_line_naming_the_holder(path, held):
    project = Project.open(path)
    project.mark_dirty()
    with pytest.raises(ProjectLockedError) as info:
        project.save()
    message = str(info.value)
    assert f"pid {held.pid}" in message and "coart train" in message and "\n" not in message
    assert project.dirty
    assert lock.holder(path) is not None and f"pid {held.pid}" in lock.holder(path)


def test_the_cli_exits_2_with_one_line_when_the_project_is_locked(path, held):
    result = subprocess.run([sys.executable, "-m", "app.cli", "train", str(path), "--method",
                             "pca"], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert result.returncode == 2
    assert result.stderr.count("\n") == 1 and "in use by" in result.stderr
    assert f"pid {held.pid}" in result.stderr


def test_a_dead_holders_lock_is_taken_over(path, held):
    held.send_signal(signal.SIGKILL)
    held.wait()
    assert lock.holder(path) is None
    project = Project.open(path)
    project.mark_dirty()
    project.save()                                   # no error: the stale lock is taken over
    assert str(os.getpid()) in (path / lock.LOCK_FILE).read_text()


def test_open_with_lock_excludes_other_writers_until_close(path):
    script = Project.open(path, lock=True)
    other = _save_in_subprocess(path)
    assert other.returncode == 2 and "in use by" in other.stderr
    script.close()
    assert _save_in_subprocess(path).returncode == 0


def _save_in_subprocess(path: Path) -> subprocess.CompletedProcess:
    code = ("import sys\nfrom model.project import Project\nfrom model.errors import CoartError\n"
            "try:\n p = Project.open(sys.argv[1]); p.mark_dirty(); p.save()\n"
            "except CoartError as e:\n print(e, file=sys.stderr); sys.exit(2)\n")
    return subprocess.run([sys.executable, "-c", code, str(path)], cwd=ROOT, text=True,
                          capture_output=True, timeout=120,
                          env={**os.environ, "PYTHONPATH": str(ROOT)})


def test_the_studio_does_not_overwrite_a_scripts_training(path):
    studio = Project.open(path)                      # open in the studio, not locked
    studio.settings["feather_width"] = 7
    studio.mark_dirty()
    script = Project.open(path, lock=True)           # `coart train --region CR5` meanwhile
    script.train(method="pca", regions=["CR5"])
    script.save()
    script.close()
    with pytest.raises(ProjectConflictError, match="changed on disk by another program"):
        studio.save()
    assert studio.dirty                              # the studio's edit is still in memory
    assert "CR5" in Project.open(path).models        # and the script's training is on disk
    studio.save(path.with_name("studio-version.coart"))   # save-as keeps both


def test_two_cli_trains_at_once_never_both_succeed_with_one_result_lost(path):
    commands = [[sys.executable, "-m", "app.cli", "train", str(path), "--method", "pca",
                 "--region", region] for region in MOUTH]
    procs = [subprocess.Popen(c, cwd=ROOT, stderr=subprocess.PIPE, text=True,
                              stdout=subprocess.DEVNULL) for c in commands]
    results = [(p.wait(timeout=300), p.stderr.read()) for p in procs]
    final = Project.open(path, strict=True).models
    for region, (code, err) in zip(MOUTH, results):
        assert code in (0, 2), err
        if code == 0:
            assert region in final                    # a success is never lost
        else:
            assert "in use by" in err.strip().splitlines()[-1]
    assert any(code == 0 for code, _ in results)


def test_read_only_refuses_to_save_over_its_folder(path):
    project = Project.open(path, read_only=True)
    project.mark_dirty()
    with pytest.raises(Exception, match="read-only"):
        project.save()
    project.save(path.with_name("elsewhere.coart"))


# ---- concurrent writers --------------------------------------------------------------------

def _writer(path: str, who: str, rounds: int, queue) -> None:
    """Alternate CLI-style (lock from open to save) and studio-style (open, then save) writes,
    each adding one mark; report which marks were committed."""
    from model.errors import CoartError
    committed, refused = [], 0
    for i in range(rounds):
        mark = f"{who}{i}"
        try:
            project = Project.open(path, lock=i % 2 == 0)
        except ProjectLockedError:
            refused += 1
            continue
        try:
            project.extra.setdefault("marks", []).append(mark)
            project.mark_dirty()
            project.save()
            committed.append(mark)
        except CoartError as err:
            assert "\n" not in str(err)
            assert isinstance(err, (ProjectLockedError, ProjectConflictError)), err
            refused += 1
        finally:
            project.close()
    queue.put((committed, refused))


def run_writers(path: Path, rounds_each: int, writers: int = 2) -> tuple[int, int]:
    ctx = mp.get_context("fork")
    queue = ctx.Queue()
    procs = [ctx.Process(target=_writer, args=(str(path), chr(97 + k), rounds_each, queue))
             for k in range(writers)]
    for p in procs:
        p.start()
    results = [queue.get(timeout=1200) for _ in procs]
    for p in procs:
        p.join()
        assert p.exitcode == 0
    committed = [m for c, _ in results for m in c]
    final = Project.open(path, strict=True).extra.get("marks", [])
    missing = set(committed) - set(final)
    assert not missing, f"committed results lost: {sorted(missing)[:10]}"
    assert len(final) == len(committed)
    return len(committed), sum(r for _, r in results)


def test_two_writers_never_lose_a_committed_result(path):
    committed, refused = run_writers(path, 20)
    assert committed + refused == 40 and committed > 0


@pytest.mark.slow
@pytest.mark.timeout(1800)
def test_a_thousand_concurrent_writer_rounds(path):
    committed, refused = run_writers(path, 500)
    assert committed + refused == 1000 and committed > 0
    print(f"1000 concurrent-writer rounds: {committed} committed, {refused} refused "
          "with one line, none lost")


# ---- the studio ----------------------------------------------------------------------------

def test_the_studio_offers_read_only_for_a_project_another_program_is_writing(qtbot, path, held):
    from app.window import Dialogs, MainWindow
    from model.settings import AppSettings

    class Answers(Dialogs):
        def __init__(self, read_only: bool):
            self.read_only, self.asked, self.errors = read_only, [], []

        def ask_open_read_only(self, parent, name, holder):
            self.asked.append(holder)
            return self.read_only

        def ask_save_changes(self, parent, name):
            return "discard"

        def show_error(self, parent, title, message):
            self.errors.append(message)

    for answer in (False, True):
        dialogs = Answers(answer)
        window = MainWindow(AppSettings(autosave_interval_s=0), dialogs=dialogs)
        qtbot.addWidget(window)
        assert window.open_project(path) is answer
        assert dialogs.asked and f"pid {held.pid}" in dialogs.asked[0]
    assert window.project.read_only
    window.project.mark_dirty()
    assert not window.save() and "read-only" in dialogs.errors[-1]
    window.close()
