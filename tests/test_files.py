"""Atomic outputs (ifproc.files) and the command line's one error path."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

import ifproc.cli as cli
import ifproc.commands as commands
from ifproc.errors import IfprocError
from ifproc.files import OutputSet, check_output_file, directory_lock, write_atomic, write_text_atomic


def test_a_failed_write_leaves_the_previous_file_and_no_temporary(tmp_path):
    p = tmp_path / "out.json"
    write_text_atomic(str(p), "old")

    def half(f):
        f.write("new, half")
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        write_atomic(str(p), half)
    assert p.read_text() == "old" and os.listdir(tmp_path) == ["out.json"]


@pytest.mark.parametrize("where", ["dir", "missing", "readonly"])
def test_unwritable_outputs_are_refused_before_any_work(tmp_path, where):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    path = {"dir": tmp_path, "missing": tmp_path / "no" / "x.json", "readonly": ro / "x.json"}[where]
    if where == "readonly" and os.access(ro, os.W_OK):  # root ignores permissions
        pytest.skip("running as root: a read-only directory is writable")
    with pytest.raises(IfprocError, match=r"--json .*(is a directory|does not exist|is not writable)"):
        check_output_file(str(path), "--json")
    with pytest.raises(IfprocError, match=r"x\.json|is a directory"):
        write_text_atomic(str(path), "x")


def test_unexpected_errors_are_one_line_and_debug_shows_the_traceback(monkeypatch, capsys):
    def boom(args):
        raise RuntimeError("a bug")

    monkeypatch.setattr(commands, "cmd_config", boom)
    monkeypatch.delenv("IFPROC_DEBUG", raising=False)
    assert cli.main(["config"]) == cli.EXIT_INTERNAL
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "internal error: RuntimeError: a bug" in err and "--debug" in err
    with pytest.raises(RuntimeError, match="a bug"):
        cli.main(["--debug", "config"])
    monkeypatch.setenv("IFPROC_DEBUG", "1")
    with pytest.raises(RuntimeError, match="a bug"):
        cli.main(["config"])


def test_os_errors_name_the_file(monkeypatch, capsys):
    def missing(args):
        raise FileNotFoundError(2, "No such file or directory", "/no/such/file")

    monkeypatch.setattr(commands, "cmd_config", missing)
    assert cli.main(["config"]) == cli.EXIT_BAD_INPUT
    assert "ifproc config: error: /no/such/file: No such file or directory" in capsys.readouterr().err


def test_a_closed_pipe_is_not_an_error():
    script = Path(sys.executable).with_name("ifproc")
    p = subprocess.Popen([str(script), "fir"], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    p.stdout.close()  # like `ifproc fir | head -0`
    assert p.wait(timeout=120) == cli.EXIT_BROKEN_PIPE
    assert b"Traceback" not in p.stderr.read()


def test_a_commit_waits_for_its_directory_lock(tmp_path):
    """Another writer renaming its set holds the directory's lock: a commit waits for it, so two
    writers' renames never interleave (docs/errors.md: the last complete writer wins)."""
    go_r, go_w = os.pipe()
    pid = os.fork()  # before the lock is taken: a child would hold it through the inherited descriptor
    if pid == 0:  # the other writer: never returns into pytest
        rc = 1
        try:
            with OutputSet() as s:
                with s.open(str(tmp_path / "a.txt")) as f:
                    f.write("a")
                os.read(go_r, 1)
                s.commit()
            rc = 0
        finally:
            os._exit(rc)
    with directory_lock(str(tmp_path)):
        os.write(go_w, b"1")
        time.sleep(0.3)
        assert not (tmp_path / "a.txt").exists()  # it waits
    assert os.waitstatus_to_exitcode(os.waitpid(pid, 0)[1]) == 0
    assert os.listdir(tmp_path) == ["a.txt"] and (tmp_path / "a.txt").read_text() == "a"


def test_atomic_files_get_the_usual_permissions(tmp_path):
    p = tmp_path / "x.txt"
    write_text_atomic(str(p), "x")
    umask = os.umask(0)
    os.umask(umask)
    assert p.stat().st_mode & 0o777 == 0o666 & ~umask


def test_an_export_that_fails_midway_leaves_no_file(ci_mcap, tmp_path, monkeypatch):
    import ifproc.formats.export as export_mod

    calls = []
    real = export_mod.decode_block

    def failing(*args, **kwargs):
        calls.append(1)
        if len(calls) == 3:
            raise OSError(28, "No space left on device")
        return real(*args, **kwargs)

    monkeypatch.setattr(export_mod, "decode_block", failing)
    out = tmp_path / "hex"
    out.mkdir()
    assert cli.main(["export", ci_mcap, "--format", "hex", "--stage", "beam", "--out", str(out)]) == 2
    assert os.listdir(out) == []  # neither a truncated channel file nor a temporary one


SIGNAL_IN_BLOCK = """
import os, signal, subprocess, sys, threading, time
from ifproc.files import signals_held
if sys.argv[1] == "thread":  # another thread may take the signal: its C handler flags the main one
    threading.Thread(target=lambda: time.sleep(5), daemon=True).start()
try:
    with signals_held():
        subprocess.run(["kill", "-" + sys.argv[2], str(os.getpid())], check=True)
        t0 = time.monotonic()
        while time.monotonic() - t0 < 0.3:
            pass
        print("block finished", flush=True)
except KeyboardInterrupt:
    print("KeyboardInterrupt", signal.getsignal(signal.SIGINT) is signal.default_int_handler)
"""


@pytest.mark.parametrize("threads", ["main-only", "thread"])
@pytest.mark.parametrize("sig", ["INT", "TERM"])
def test_signals_held_defers_a_signal_to_the_end_of_the_block(threads, sig):
    # SIGTERM has no Python handler here: its default action ends the process, after the block.
    r = subprocess.run([sys.executable, "-c", SIGNAL_IN_BLOCK, threads, sig], capture_output=True, text=True)
    if sig == "INT":
        assert r.returncode == 0 and r.stdout.split("\n")[:2] == ["block finished", "KeyboardInterrupt True"], r
    else:
        assert r.returncode == -15 and r.stdout == "block finished\n", r


def test_signal_handlers_leave_an_ignored_signal_ignored():
    import signal

    from ifproc.files import signal_handlers

    def mine(signum, frame):
        raise AssertionError("not to be called")

    old = signal.signal(signal.SIGINT, signal.SIG_IGN)  # as a shell's `&` leaves it
    try:
        with signal_handlers({signal.SIGINT: mine, signal.SIGTERM: mine}):
            assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
            assert signal.getsignal(signal.SIGTERM) is mine
        assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
        assert signal.getsignal(signal.SIGTERM) is not mine
    finally:
        signal.signal(signal.SIGINT, old)


def test_the_console_script_leaves_no_start_up_handler_behind():
    """After the command, a signal is not reported as one 'during start-up' (ifproc._entry)."""
    code = (
        "import signal, sys; import ifproc._entry as e; sys.argv = ['ifproc', 'config']; e.main();"
        "print(signal.getsignal(signal.SIGINT) is signal.default_int_handler,"
        " signal.getsignal(signal.SIGTERM) is signal.SIG_DFL)"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0 and r.stdout.strip().splitlines()[-1] == "True True", r


@pytest.mark.parametrize("threads", [1, 2])
def test_the_console_script_ends_without_tear_down_only_when_nothing_is_left(threads):
    """ifproc._entry.console: after the command, the process ends at once (its output flushed)
    when one thread is left; with another thread alive it returns, as a plain exit would."""
    code = (
        "import sys, threading; import ifproc._entry as e; sys.argv = ['ifproc', 'config']\n"
        "done = threading.Event()\n"
        f"if {threads} > 1: threading.Thread(target=done.wait).start()\n"
        "rc = e.console(); print('returned', rc); done.set()"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and "[rates]" in r.stdout, r
    assert ("returned 0" in r.stdout) == (threads > 1), r.stdout[-200:]


@pytest.mark.parametrize("closed", ["stdout", "stderr"])
def test_the_console_script_with_a_closed_stream_keeps_its_exit_code(closed):
    """A descriptor closed when Python started (sys.stdout or sys.stderr None): the exit code is
    the command's, as with a plain exit (not an AttributeError from the flush), and no traceback."""
    redirect = ">&-" if closed == "stdout" else "2>&-"

    def run(call: str) -> subprocess.CompletedProcess:
        code = f"import sys; import ifproc._entry as e; sys.argv = ['ifproc', 'config']; sys.exit(e.{call}())"
        return subprocess.run(
            ["sh", "-c", f'"$0" -c "$1" {redirect}', sys.executable, code], capture_output=True, text=True
        )

    plain, console = run("main"), run("console")
    assert console.returncode == plain.returncode == (0 if closed == "stderr" else 3), (plain, console)
    assert "Traceback" not in console.stderr, console


def test_end_now_runs_the_exit_handlers(tmp_path):
    """ifproc.files.end_now runs what Python's exit would run before it ends the process."""
    mark = tmp_path / "ran"
    code = (
        "import atexit, pathlib, sys; from ifproc.files import end_now\n"
        f"atexit.register(lambda: pathlib.Path({str(mark)!r}).write_text('yes'))\n"
        "print('out'); end_now(3)"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 3 and r.stdout == "out\n" and mark.read_text() == "yes", r
