"""The one rule for output folders (docs/output-folders.md), command by command: nothing outside
--out is written or deleted, --force replaces only what fopid wrote, a planted link is replaced and
not written through, one command per folder, a refused run leaves no folder, Ctrl-C ends in one
line and exit 130 with no output that looks complete."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from fopid.runtime.cli import main
from fopid.runtime.sim import outfolder

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "derive"))
from model_builders import pendulum, write  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
CFG = str(ROOT / "configs" / "rojas_fopd.toml")


def sentinels(folder: Path) -> dict:
    """A few files and a subfolder of the user's; returns their contents by name."""
    (folder / "sub").mkdir(parents=True, exist_ok=True)
    files = {"notes.txt": "mine", "sub/data.csv": "t,y\n0,1\n", "main.c": "int main(void){return 0;}\n"}
    for name, text in files.items():
        (folder / name).write_text(text)
    return files


def intact(folder: Path, files: dict) -> bool:
    return all((folder / n).is_file() and (folder / n).read_text() == t for n, t in files.items())


def short_config(tmp_path: Path) -> Path:
    """rojas_fopd for 0.05 s (50 samples): the writers run, the loop takes no time."""
    text = Path(CFG).read_text().replace("duration = 3.0", "duration = 0.05")
    assert "duration = 0.05" in text
    p = tmp_path / "short.toml"
    p.write_text(text)
    return p


# --- export --force ------------------------------------------------------------------------------

def test_export_into_the_current_folder_with_force_deletes_nothing(tmp_path, monkeypatch, capsys):
    cwd = tmp_path / "work"
    files = sentinels(cwd)
    monkeypatch.chdir(cwd)
    assert main(["export", "controller", CFG, "--out", ".", "--force", "--no-target"]) == 2
    err = capsys.readouterr().err
    assert "--out: '.' is the current folder" in err and "Traceback" not in err
    assert intact(cwd, files) and sorted(os.listdir(cwd)) == ["main.c", "notes.txt", "sub"]


def test_export_force_refuses_an_ancestor_of_the_current_folder(tmp_path, monkeypatch, capsys):
    files = sentinels(tmp_path)
    (tmp_path / "deep" / "er").mkdir(parents=True)
    monkeypatch.chdir(tmp_path / "deep" / "er")
    assert main(["export", "plant", CFG, "--out", "../..", "--force"]) == 2
    assert "is an ancestor of the current folder" in capsys.readouterr().err
    assert intact(tmp_path, files)


def test_export_force_refuses_a_folder_that_fopid_did_not_write(tmp_path, capsys):
    out = tmp_path / "mine"
    files = sentinels(out)
    assert main(["export", "controller", CFG, "--out", str(out), "--force", "--no-target"]) == 2
    err = capsys.readouterr().err
    assert "was not written by fopid (no .fopid-output in it)" in err and err.count("\n") == 1
    assert intact(out, files)


def test_export_force_on_a_symlinked_out_is_refused_in_words(tmp_path, capsys):
    real = tmp_path / "real"
    outfolder.write_text(real / "x.c", "x")  # even a folder with fopid's marker in it
    (real / outfolder.MARKER).write_text(json.dumps({"generator": "fopid", "command": "export", "files": ["x.c"]}))
    (tmp_path / "link").symlink_to(real, target_is_directory=True)
    assert main(["export", "controller", CFG, "--out", str(tmp_path / "link"), "--force", "--no-target"]) == 2
    err = capsys.readouterr().err
    assert "is a link; --force replaces only a real folder" in err and "rmtree" not in err
    assert (real / "x.c").read_text() == "x"


def test_force_replaces_the_files_of_fopids_previous_export_and_keeps_the_users(tmp_path):
    from fopid.runtime.export.controller import ExportError, write_folder

    out = tmp_path / "exp"
    write_folder({"a.c": "first", "cm4/startup.c": "s"}, out, force=False)
    (out / "my_main.c").write_text("mine")
    with pytest.raises(ExportError, match="exists and is not empty; give --force"):
        write_folder({"b.c": "second"}, out, force=False)
    write_folder({"b.c": "second"}, out, force=True)
    assert sorted(p.relative_to(out).as_posix() for p in out.rglob("*") if p.name not in outfolder.OWN) == \
        ["b.c", "my_main.c"]
    marker = json.loads((out / outfolder.MARKER).read_text())
    assert marker["complete"] is True and marker["files"] == ["b.c"] and marker["command"] == "export"



def test_force_with_a_hand_edited_marker_removes_no_folder_and_nothing_outside(tmp_path):
    # the trial: --force carried a hostile marker's ../ entries into the new marker; a listed folder was
    # removed whole (rmtree). fopid lists files only: folders, ../ and absolute entries are left alone
    from fopid.runtime.export.controller import write_folder

    out, outside = tmp_path / "exp", tmp_path / "outside.txt"
    write_folder({"a.c": "first"}, out, force=False)
    (out / "data").mkdir()
    (out / "data" / "log.csv").write_text("t,y\n")
    outside.write_text("keep")
    marker = json.loads((out / outfolder.MARKER).read_text())
    marker["files"] += ["data", "../outside.txt", str(outside), "", 7]
    (out / outfolder.MARKER).write_text(json.dumps(marker))
    write_folder({"b.c": "second"}, out, force=True)
    assert (out / "data" / "log.csv").read_text() == "t,y\n" and outside.read_text() == "keep"
    assert json.loads((out / outfolder.MARKER).read_text())["files"] == ["b.c"]

# --- folders that are never an output -------------------------------------------------------------

@pytest.mark.parametrize("which", ["root", "empty", "home", "cwd"])
def test_root_empty_home_and_current_folder_are_refused(which, tmp_path, monkeypatch, capsys):
    home, cwd = tmp_path / "home", tmp_path / "home" / "project"
    cwd.mkdir(parents=True)
    monkeypatch.setenv("HOME", str(home))
    monkeypatch.chdir(cwd)
    before_root = set(os.listdir("/"))
    out = {"root": "/", "empty": "", "home": str(home), "cwd": str(cwd)}[which]
    assert main(["lti", "1/(s+1)", "--step", "2", "--out", out]) == 2
    err = capsys.readouterr().err
    assert err.startswith("fopid: error: --out: ") and err.count("\n") == 1
    assert "name a new" in err  # what is allowed
    assert set(os.listdir("/")) == before_root and os.listdir(cwd) == [] and os.listdir(home) == ["project"]


# --- a planted link is replaced, not written through -------------------------------------------------

def plant_link(out: Path, name: str, outside: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    (out / name).symlink_to(outside)


def test_simulate_replaces_a_planted_link_instead_of_writing_through_it(tmp_path, capsys):
    outside = tmp_path / "precious.txt"
    outside.write_text("do not touch")
    out = tmp_path / "o"
    for name in ("metrics.json", "trajectory.csv", "joint1.png"):
        plant_link(out, name, outside)
    assert main(["simulate", str(short_config(tmp_path)), "--out", str(out)]) == 0
    assert outside.read_text() == "do not touch"
    assert not (out / "metrics.json").is_symlink() and json.loads((out / "metrics.json").read_text())["joints"]
    assert (out / "trajectory.csv").read_text().startswith("t,")
    assert json.loads((out / outfolder.MARKER).read_text())["complete"] is True
    assert not [p for p in out.iterdir() if p.name.endswith(".tmp")]  # no temporary file left


def test_lti_out_replaces_a_planted_link(tmp_path, capsys):
    outside = tmp_path / "precious.txt"
    outside.write_text("do not touch")
    out = tmp_path / "o"
    plant_link(out, "lti.json", outside)
    plant_link(out, "step.csv", outside)
    assert main(["lti", "1/(s+1)", "--step", "2", "--out", str(out)]) == 0
    assert outside.read_text() == "do not touch"
    assert json.loads((out / "lti.json").read_text())["dc_gain"] == pytest.approx(1.0)


def derive_into(out: Path, model: Path, capsys=None) -> int:
    from fopid.derive.__main__ import main as derive_main

    return derive_main(["--model", str(model), "--out", str(out)])


def listed(out: Path) -> set[str]:
    return set(json.loads((out / "manifest.json").read_text())["files"]) | {"manifest.json"}


def present(out: Path) -> set[str]:
    return {p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file() and p.name not in outfolder.OWN
            and "__pycache__" not in p.parts}


def test_derive_model_replaces_a_planted_manifest_link(tmp_path, capsys):
    outside = tmp_path / "precious.json"
    outside.write_text("{}")
    out = tmp_path / "m"
    plant_link(out, "manifest.json", outside)
    assert derive_into(out, write(tmp_path / "a.toml", pendulum(name="alpha"))) == 0
    assert outside.read_text() == "{}" and not (out / "manifest.json").is_symlink()
    assert present(out) == listed(out)


def test_a_second_model_into_one_folder_leaves_only_its_files(tmp_path, capsys):
    out = tmp_path / "m"
    assert derive_into(out, write(tmp_path / "a.toml", pendulum(name="alpha"))) == 0
    first = present(out)
    assert any(n.startswith("alpha") for n in first)
    assert derive_into(out, write(tmp_path / "b.toml", pendulum(name="beta"))) == 0
    now = present(out)
    assert not any(n.startswith("alpha") for n in now) and any(n.startswith("beta") for n in now)
    assert now == listed(out)  # the manifest lists exactly the files there
    assert json.loads((out / "manifest.json").read_text())["module"] == "beta"


# --- one command per folder; refused runs leave nothing ---------------------------------------------

def test_a_second_command_on_a_locked_folder_is_refused(tmp_path, capsys):
    out = tmp_path / "o"
    with outfolder.OutFolder(out, "tune spec"):  # what a running tune holds
        assert main(["simulate", str(short_config(tmp_path)), "--out", str(out)]) == 2
        err = capsys.readouterr().err
        assert f"is being written by another fopid tune spec (pid {os.getpid()})" in err
        assert not (out / "metrics.json").exists()
        assert derive_into(out, write(tmp_path / "a.toml", pendulum(name="alpha"))) == 2
        assert "being written by another fopid tune spec" in capsys.readouterr().err
        assert not (out / "manifest.json").exists()
    assert main(["simulate", str(short_config(tmp_path)), "--out", str(out)]) == 0  # released


def test_a_refused_run_leaves_no_folder(tmp_path, capsys):
    out = tmp_path / "new" / "deeper"
    assert main(["analyze", str(tmp_path / "missing.toml"), "--out", str(out)]) == 2
    assert "missing.toml" in capsys.readouterr().err
    assert not (tmp_path / "new").exists()


def test_a_refused_run_keeps_an_existing_folder_as_it_was(tmp_path, capsys):
    out = tmp_path / "o"
    assert main(["simulate", str(short_config(tmp_path)), "--out", str(out)]) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir() if p.name != outfolder.LOCK}
    assert main(["analyze", str(tmp_path / "missing.toml"), "--out", str(out)]) == 2
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.name != outfolder.LOCK} == before


# --- Ctrl-C ----------------------------------------------------------------------------------------

def test_ctrl_c_in_process_leaves_the_folder_marked_incomplete(tmp_path, monkeypatch, capsys):
    from fopid.runtime.sim import plots

    def interrupted(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(plots, "plot_run", interrupted)  # after trajectory.csv and metrics.json
    out = tmp_path / "o"
    try:
        code = main(["simulate", str(short_config(tmp_path)), "--out", str(out)])
    except KeyboardInterrupt:
        pytest.fail("Ctrl-C left fopid's main as a KeyboardInterrupt (a traceback at the terminal)")
    assert code == 130
    err = capsys.readouterr().err
    assert err.startswith("fopid: interrupted (Ctrl-C)") and err.count("\n") == 1 and "Traceback" not in err
    marker = json.loads((out / outfolder.MARKER).read_text())
    assert marker["complete"] is False and "metrics.json" in marker["files"]


@pytest.mark.slow
def test_ctrl_c_during_tune_spec_is_one_line_and_exit_130(tmp_path):
    out = tmp_path / "tuned"
    cmd = [sys.executable, "-m", "fopid.runtime", "tune", "spec", CFG, "--out", str(out), "--family", "PD",
           "--steps", "0.2", "--budget", "2000", "--workers", "1", "--quiet"]
    # a terminal's Ctrl-C assumes the default disposition (a background job may inherit it ignored)
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.time() + 30
    while time.time() < deadline and not ((out / outfolder.LOCK).exists() and (out / outfolder.LOCK).read_text()):
        time.sleep(0.05)
    time.sleep(1.0)  # into the search
    assert p.poll() is None
    p.send_signal(signal.SIGINT)
    try:
        stdout, stderr = p.communicate(timeout=60)
    finally:
        p.kill()  # never left running when the assertion below fails
    assert p.returncode == 130, stderr
    assert stderr.startswith("fopid: interrupted (Ctrl-C)") and stderr.count("\n") == 1, stderr
    assert not (out / "tuning.json").exists() and not (out / "report.md").exists()
    assert not out.exists() or json.loads((out / outfolder.MARKER).read_text())["complete"] is False


def derive_started(p: subprocess.Popen) -> None:
    """Wait until fopid has started its derive process (on a loaded machine the imports take seconds),
    then a second into the derivation."""
    children = Path(f"/proc/{p.pid}/task/{p.pid}/children")
    deadline = time.time() + 60
    while time.time() < deadline and p.poll() is None and not (children.exists() and children.read_text().split()):
        time.sleep(0.05)
    time.sleep(1.0)
    assert p.poll() is None


@pytest.mark.slow
def test_ctrl_c_during_derive_is_one_line_and_exit_130(tmp_path):
    # the whole derivation (4-8 s): the terminal's Ctrl-C reaches fopid and its derive process alike
    p = subprocess.Popen([sys.executable, "-m", "fopid.runtime", "derive", "--out", str(tmp_path / "g")],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    derive_started(p)
    os.killpg(p.pid, signal.SIGINT)
    stdout, stderr = p.communicate(timeout=60)
    assert p.returncode == 130, stderr
    assert stderr.startswith("fopid derive: interrupted (Ctrl-C)") and stderr.count("\n") == 1, stderr
    assert "derived" not in stdout  # no summary of a finished derivation



@pytest.mark.slow
def test_a_ctrl_c_sent_to_fopid_alone_stops_its_derive_process(tmp_path):
    # the trial: `kill -INT <fopid>` during `fopid derive` was held for 5 s before it was passed on, so the
    # derivation finished with exit 0 and a complete marker; it is passed on at once
    p = subprocess.Popen([sys.executable, "-m", "fopid.runtime", "derive", "--out", str(tmp_path / "g")],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    derive_started(p)
    p.send_signal(signal.SIGINT)  # to fopid only, not to its process group
    try:
        stdout, stderr = p.communicate(timeout=60)
    finally:
        p.kill()
    assert p.returncode == 130, stderr
    assert stderr.startswith("fopid derive: interrupted (Ctrl-C)") and stderr.count("\n") == 1, stderr
    assert "derived" not in stdout

@pytest.mark.parametrize("own, plant", [(".fopid-lock", "folder"), (".fopid-lock", "link"), (".fopid-output", "folder")])
def test_a_folder_or_link_at_fopids_own_file_names_is_refused_in_words(tmp_path, monkeypatch, capsys, own, plant):
    # the fresh-clone trial: these printed errno text ("Too many levels of symbolic links", "[Errno 21] Is a
    # directory"); now one line naming the file and what to do, and nothing written
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "o"
    out.mkdir()
    if plant == "folder":
        (out / own).mkdir()
    else:
        (out / own).symlink_to(tmp_path / "elsewhere")
    assert main(["simulate", str(short_config(tmp_path)), "--out", "o"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == (f"fopid: error: --out: 'o/{own}' is a {plant if plant == 'folder' else 'link'}; fopid keeps its "
                   f"own {'lock' if own == '.fopid-lock' else 'marker'} file there: remove it, or use another folder")
    assert sorted(p.name for p in out.iterdir()) == [own] and not (tmp_path / "elsewhere").exists()


def test_a_folder_at_an_output_files_name_keeps_the_computed_file_beside_it(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "o"
    (out / "metrics.json").mkdir(parents=True)
    assert main(["simulate", str(short_config(tmp_path)), "--out", "o"]) == 2
    err = capsys.readouterr().err
    assert "Errno" not in err and "metrics.json is a folder" in err and "kept as metrics.json.fopid-new" in err
    kept = json.loads((out / "metrics.json.fopid-new").read_text())
    assert kept["joints"] and (out / "metrics.json").is_dir()


def test_a_folder_claimed_twice_in_one_command_is_one_folder_and_its_lock_is_emptied_after(tmp_path):
    # the mutation check's survivors: a capability and its caller may both claim --out (one lock, not a
    # second flock that would refuse the command's own folder), and the lock file names no holder once
    # the command ended (a later command reads it to name who holds the folder)
    out = tmp_path / "o"
    with outfolder.command_scope("simulate") as claimed:
        assert outfolder.claim(out) == out and outfolder.claim(str(out)) == Path(str(out))
        assert len(claimed) == 1
        assert (out / outfolder.LOCK).read_text() == f"{os.getpid()} simulate\n"
        outfolder.write_text(out / "a.txt", "x")
    assert (out / outfolder.LOCK).read_text() == ""
    assert json.loads((out / outfolder.MARKER).read_text())["files"] == ["a.txt"]
