"""The console command as a shell runs it (issue 31 trial): a closed pipe on stdout, and Ctrl-C while
the command line is still being imported."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "configs" / "rojas_fopd.toml"


def test_a_closed_stdout_pipe_lets_the_run_finish_its_files(tmp_path):
    # `fopid simulate ... | head -1` ended with "[Errno 32] Broken pipe", exit 2, and a folder marked
    # incomplete although every file had been written. The read end is closed before the child prints,
    # so its first line meets EPIPE whatever the buffering.
    out = tmp_path / "o"
    proc = subprocess.Popen([sys.executable, "-m", "fopid.runtime", "simulate", str(CONFIG), "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=tmp_path)
    proc.stdout.close()
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=300) == 0, err
    assert "Broken pipe" not in err and "Traceback" not in err and "Exception ignored" not in err
    marker = json.loads((out / ".fopid-output").read_text())
    assert marker["complete"] is True
    assert {"metrics.json", "trajectory.csv"} <= set(marker["files"])
    assert json.loads((out / "metrics.json").read_text())["joints"]


def test_ctrl_c_while_the_command_line_is_imported_is_one_line_and_exit_130(tmp_path):
    # a Ctrl-C in the first ~0.25 s (NumPy and the capabilities being imported) printed a KeyboardInterrupt
    # traceback and died by the signal; a finder that raises it where the import happens makes it exact
    code = ("import sys\n"
            "class Interrupt:\n"
            "    def find_spec(self, name, path=None, target=None):\n"
            "        if name == 'fopid.runtime.cli':\n"
            "            raise KeyboardInterrupt\n"
            "sys.meta_path.insert(0, Interrupt())\n"
            "sys.argv = ['fopid', 'lti', '--margins', '--', '1/(s+1)']\n"
            "from fopid.runtime.__main__ import main\n"
            "sys.exit(main())\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert proc.returncode == 130
    assert proc.stderr.strip().splitlines() == ["fopid: interrupted (Ctrl-C) while starting; nothing written"]
    assert proc.stdout == "" and list(tmp_path.iterdir()) == []


def test_the_console_script_is_the_entry_that_handles_start_up():
    # the installed `fopid` must be this entry, not fopid.runtime.cli:main (which imports before its try)
    import tomllib

    scripts = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]
    assert scripts["fopid"] == "fopid.runtime.__main__:main"


def test_a_ctrl_c_swallowed_where_it_was_raised_still_stops_the_command(monkeypatch, capsys):
    # the trial: a SIGINT landing in an importlib weakref callback was printed as "Exception ignored ...
    # KeyboardInterrupt" and tune spec ran on past a minute; fopid's main now remembers every SIGINT
    # (fopid.runtime.sim.interrupts), so the command ends at its next check, or when it returns
    import os
    import signal

    from fopid.runtime.cli import main
    from fopid.runtime.sim import interrupts

    def swallowing(args):
        try:
            os.kill(os.getpid(), signal.SIGINT)  # delivered here, in the main thread
        except KeyboardInterrupt:
            pass  # what a finalizer does with it
        return 0

    from fopid.runtime.cli import fo as fo_cli

    # a pytest-xdist worker ignores SIGINT (and fopid leaves an ignored SIGINT ignored): a terminal's default
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)

    monkeypatch.setattr(fo_cli, "run", swallowing)  # `fopid fo ...` runs the handler above
    assert main(["fo", "approx", "--method", "maione", "--nu", "0.5", "--order", "3", "--band", "0.1", "100"]) == 130
    assert capsys.readouterr().err.strip() == "fopid: interrupted (Ctrl-C); nothing written"
    assert interrupts._WATCHING == []  # the watch ends with the command
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # the command's latch is gone
    signal.signal(signal.SIGINT, previous)
