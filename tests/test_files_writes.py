"""How every output is written (``tamp_core/files.py``: :func:`write_text`, :func:`replacing`)
and checked before the work (:func:`output_dir`, :func:`output_file`): issue 24, items 2 and 3.

A write is whole or not at all (a temporary file beside the target, fsynced, renamed onto it),
never through a symlink; an output that cannot be written is refused before anything else is
done. ``docs/reliability.md`` states these promises; the CLI's side of them is in
``tests/test_reliability.py``.
"""

from __future__ import annotations

import errno
import os
import signal
import stat
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from tamp_core.cli import main
from tamp_core.errors import InputError
from tamp_core.files import (
    TEMPORARY_SUFFIX,
    output_dir,
    output_file,
    refuse_symlink,
    replacing,
    write_text,
)
from tamp_core.plan import load_plan


def temporaries(folder: Path) -> list[Path]:
    return sorted(folder.glob(f".*{TEMPORARY_SUFFIX}"))


def unwritable(folder: Path) -> Path | None:
    """A folder that exists and cannot be written in, whoever runs the test: ``folder`` made
    without write permission, or (as root, whom permissions do not stop) /sys, where no file
    can be made; None when neither refuses a new file."""
    folder.mkdir()
    folder.chmod(0o500)
    for candidate in (folder, Path("/sys")):
        try:
            (candidate / ".probe").touch()
        except OSError:
            return candidate
        (candidate / ".probe").unlink()
    return None


def unwritable_folder(tmp_path: Path) -> Path:
    """:func:`unwritable` in ``tmp_path``, or the test is skipped."""
    found = unwritable(tmp_path / "read-only")
    if found is None:
        pytest.skip("no folder here refuses a new file (root, and /sys is writable)")
    return found


# --------------------------------------------------------------------- whole or not at all


def test_write_text_replaces_the_file_and_leaves_no_temporary(tmp_path: Path) -> None:
    path = tmp_path / "plan.json"
    write_text(path, "old\n")
    write_text(path, "new\n")
    assert path.read_text() == "new\n"
    assert temporaries(tmp_path) == []


def test_an_error_in_the_block_leaves_the_old_file(tmp_path: Path) -> None:
    path = tmp_path / "plan.json"
    path.write_text("old\n")
    with pytest.raises(RuntimeError), replacing(path) as temporary:
        temporary.write_text("half a")
        raise RuntimeError("killed half way")
    assert path.read_text() == "old\n"
    assert temporaries(tmp_path) == []


def test_a_full_disk_is_one_line_and_leaves_the_old_file(tmp_path: Path) -> None:
    path = tmp_path / "plan.json"
    path.write_text("old\n")
    full = "cannot write: No space left on device"
    with pytest.raises(InputError, match=full) as err, replacing(path) as temporary:
        temporary.write_text("half a")
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
    assert err.value.source == str(path)
    assert path.read_text() == "old\n"
    assert temporaries(tmp_path) == []


def test_permissions_are_kept_or_follow_the_umask(tmp_path: Path) -> None:
    kept = tmp_path / "kept.json"
    kept.write_text("old\n")
    kept.chmod(0o640)
    write_text(kept, "new\n")
    assert stat.S_IMODE(kept.stat().st_mode) == 0o640
    assert _new_file_mode(tmp_path, 0o027) == 0o640


def _new_file_mode(folder: Path, umask: int) -> int:
    """The permission bits of a file :func:`write_text` creates in ``folder`` under ``umask``."""
    mask = os.umask(umask)
    try:
        write_text(folder / "new.json", "new\n")
    finally:
        os.umask(mask)
    return stat.S_IMODE((folder / "new.json").stat().st_mode)


def test_a_long_name_still_gets_a_temporary(tmp_path: Path) -> None:
    path = tmp_path / ("p" * 250)
    write_text(path, "x")
    assert path.read_text() == "x"


# --------------------------------------------------------------------- never through a symlink


def test_a_symlink_is_refused_and_its_target_untouched(tmp_path: Path) -> None:
    target = tmp_path / "elsewhere.txt"
    target.write_text("precious\n")
    link = tmp_path / "out" / "plan.json"
    link.parent.mkdir()
    link.symlink_to(target)
    with pytest.raises(InputError, match="is a symlink; outputs are never written through one"):
        write_text(link, "overwritten\n")
    assert target.read_text() == "precious\n"
    assert link.is_symlink()
    assert temporaries(link.parent) == []


def test_a_dangling_symlink_creates_nothing_outside(tmp_path: Path) -> None:
    outside = tmp_path / "outside" / "created.txt"
    outside.parent.mkdir()
    link = tmp_path / "out" / "plan.json"
    link.parent.mkdir()
    link.symlink_to(outside)
    with pytest.raises(InputError, match="symlink"):
        write_text(link, "x")
    with pytest.raises(InputError, match="symlink"):
        output_file(link, "tamp solve", "--out")
    assert not outside.exists()
    assert list(outside.parent.iterdir()) == []


def test_what_is_not_a_regular_file_is_not_replaced(tmp_path: Path) -> None:
    """A rename would replace a pipe or a device (``-o /dev/null`` as root) by a file."""
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    with pytest.raises(InputError, match="not a regular file"):
        write_text(fifo, "x")
    with pytest.raises(InputError, match="not a regular file") as err:
        output_file(fifo, "tamp generate", "-o")
    assert (err.value.source, err.value.field) == ("tamp generate", "-o")
    assert stat.S_ISFIFO(fifo.lstat().st_mode)
    with pytest.raises(InputError, match="is a folder, not a file"):
        write_text(tmp_path, "x")


def test_output_checks_refuse_a_symlink_naming_the_flag(tmp_path: Path) -> None:
    real = tmp_path / "real"
    real.mkdir()
    (tmp_path / "folder-link").symlink_to(real)
    (tmp_path / "file-link.png").symlink_to(real / "x.png")
    with pytest.raises(InputError, match="symlink") as err:
        output_dir(tmp_path / "folder-link", "tamp solve", "--out")
    assert (err.value.source, err.value.field) == ("tamp solve", "--out")
    with pytest.raises(InputError, match="symlink") as err:
        output_file(tmp_path / "file-link.png", "tamp show", "-o", (".png",))
    assert (err.value.source, err.value.field) == ("tamp show", "-o")
    with pytest.raises(InputError, match="symlink"):
        refuse_symlink(tmp_path / "folder-link", "x", "")
    # only the last component counts: the folders above are the user's way to name a path
    assert output_file(tmp_path / "folder-link" / "x.png", "tamp show", "-o") is not None
    assert list(real.iterdir()) == []


# --------------------------------------------------------------------- checked before the work


def test_a_folder_that_cannot_be_written_is_refused(tmp_path: Path) -> None:
    folder = unwritable_folder(tmp_path)
    with pytest.raises(InputError, match="cannot write in the folder") as err:
        output_dir(folder, "tamp solve", "--out")
    assert (err.value.source, err.value.field) == ("tamp solve", "--out")
    with pytest.raises(InputError, match="cannot write in the folder") as err:
        output_file(folder / "x.png", "tamp show", "-o", (".png",))
    assert (err.value.source, err.value.field) == ("tamp show", "-o")


def test_the_check_leaves_nothing_behind(tmp_path: Path) -> None:
    output_dir(tmp_path / "out", "tamp solve", "--out")
    output_file(tmp_path / "out" / "plan.json", "tamp solve", "--out")
    assert list((tmp_path / "out").iterdir()) == []


# --------------------------------------------------------------------- kill -9 during a write

WRITER = textwrap.dedent(
    """
    import sys
    from tamp_core.plan import load_plan, save_plan

    source, out, a, b = sys.argv[1:]
    plan = load_plan(source)
    versions = [
        plan.model_copy(update={"actions": plan.actions * (3000 // len(plan.actions))}),
        plan.model_copy(update={"actions": plan.actions * (4000 // len(plan.actions))}),
    ]
    save_plan(versions[0], a)
    save_plan(versions[1], b)
    save_plan(versions[0], out)
    print("ready", flush=True)
    while True:
        for version in versions:
            save_plan(version, out)
    """
)


@pytest.fixture(scope="module")
def small_plan(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("plan")
    problem = folder / "op3.yaml"
    assert main(["generate", "op", "--size", "3", "--seed", "0", "-o", str(problem)]) == 0
    assert main(["solve", str(problem), "--pipeline", "smp2", "--out", str(folder)]) == 0
    return folder / "plan.json"


@pytest.mark.slow
def test_a_kill_9_during_save_plan_leaves_the_old_plan_or_the_new(
    tmp_path: Path, small_plan: Path
) -> None:
    """A process saving a plan of about 1 MB over and over is killed by SIGKILL at several
    points: after a few delays, and as soon as a temporary file is seen (the kill lands while
    the new plan is written or flushed; tried again until one does). Each time ``plan.json``
    is, byte for byte, one of the two plans it alternates between, and at most one temporary
    file (``.plan.json.*.tmp``) is left, never read."""
    expected: set[bytes] = set()
    kills = [0.0, 0.031, 0.089, 0.21, "writing", "writing", "writing"]
    caught_writing = sum(_kill_a_writer(tmp_path, small_plan, when, expected) for when in kills)
    for _ in range(20):
        if caught_writing:
            break
        caught_writing += _kill_a_writer(tmp_path, small_plan, "writing", expected)
    assert caught_writing >= 1  # a kill landed while a new plan was being written


def _kill_a_writer(folder: Path, source: Path, when: float | str, expected: set[bytes]) -> int:
    """Start the writer, kill it ``when`` (seconds after its first plan, or ``"writing"``),
    check what it left; the number of temporary files it left (0 or 1), now removed."""
    out, a, b = folder / "plan.json", folder / "a.json", folder / "b.json"
    writer = subprocess.Popen(
        [sys.executable, "-c", WRITER, str(source), str(out), str(a), str(b)],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert writer.stdout is not None
        assert writer.stdout.readline() == "ready\n"
        if when == "writing":
            while not temporaries(folder) and writer.poll() is None:
                time.sleep(0.0005)
        else:
            time.sleep(float(when))  # where the kill lands, not a timing check
        writer.send_signal(signal.SIGKILL)
        assert writer.wait() == -signal.SIGKILL
    finally:
        writer.kill()
        writer.wait()
        if writer.stdout is not None:
            writer.stdout.close()
    if not expected:
        expected |= {a.read_bytes(), b.read_bytes()}
        assert len(expected) == 2 and min(map(len, expected)) > 500_000
    assert out.read_bytes() in expected
    assert load_plan(out).status == "solved"
    left = [p for p in folder.iterdir() if p.name not in {"plan.json", "a.json", "b.json"}]
    assert len(left) <= 1, left
    for stale in left:
        assert stale.name.startswith(".plan.json.") and stale.name.endswith(".tmp")
        stale.unlink()
    return len(left)


def test_a_new_file_is_0o666_less_the_umask(tmp_path: Path) -> None:
    """Under umask 022 (others may read, not write) a new file is 0o644: read and write for
    its owner, read for the rest, executable by no one."""
    assert _new_file_mode(tmp_path, 0o022) == 0o644


def test_a_folder_that_does_not_exist_is_one_line_naming_the_file(tmp_path: Path) -> None:
    path = tmp_path / "missing" / "plan.json"
    with pytest.raises(InputError) as err:
        write_text(path, "x")
    assert str(err.value) == f"{path}: cannot write: No such file or directory"


def test_a_taken_temporary_name_is_passed_over_until_a_free_one(tmp_path, monkeypatch) -> None:
    """Names are drawn at random; one taken is skipped, and after 100 taken in a row the
    write is refused, naming the file."""
    import tamp_core.files

    names = iter(["aaaa", "bbbb"])
    drawn: list[str] = []

    def token_hex(_n: int) -> str:
        drawn.append(next(names, "cccc"))
        return drawn[-1]

    monkeypatch.setattr(tamp_core.files.secrets, "token_hex", token_hex)
    path = tmp_path / "plan.json"
    (tmp_path / f".plan.json.aaaa{TEMPORARY_SUFFIX}").write_text("")
    write_text(path, "x")
    assert (path.read_text(), drawn) == ("x", ["aaaa", "bbbb"])
    (tmp_path / f".plan.json.cccc{TEMPORARY_SUFFIX}").write_text("")
    drawn.clear()
    with pytest.raises(InputError) as err:
        write_text(path, "y")
    assert str(err.value) == f"{path}: cannot write: no free temporary name beside it"
    assert (len(drawn), path.read_text()) == (100, "x")
