"""A tuned config written away from its source config still names the same model file (the fresh-clone
trial of issue 31: `tune freq` and `tune relay` copied ``model = "model.toml"`` as written, so their
tuned.toml was refused by `fopid simulate`; `tune spec` re-based it). One rule, the config writer's."""
from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from fopid.runtime.cli import main
from fopid.runtime.sim.config import load_experiment
from fopid.runtime.sim.config_writer import rebased
from fopid.runtime.sim.tomlfile import load_toml

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture
def user_config(tmp_path):
    """configs/lino_servo_piv.toml beside a user's copy of its model file, named by a relative path."""
    a = tmp_path / "A"
    a.mkdir()
    shutil.copy(ROOT / "models" / "lino_servo.toml", a / "model.toml")
    text = (ROOT / "configs" / "lino_servo_piv.toml").read_text()
    lines = [('model = "model.toml"' if line.startswith("model =") else line) for line in text.splitlines()]
    assert 'model = "model.toml"' in lines
    (a / "cfg.toml").write_text("\n".join(lines) + "\n")
    return a / "cfg.toml"


def _names_the_users_model(tuned: Path, model: Path) -> None:
    spec = load_toml(tuned, "config", ValueError)["experiment"]["model"]
    assert not Path(spec).is_absolute()  # the folders can move together
    assert (tuned.parent / spec).resolve() == model.resolve()
    assert load_experiment(tuned).n_joints == 1  # fopid simulate reads it


@pytest.mark.parametrize("command, files", [
    # this PI^lambda D^alpha chatters on 47 % of the rig's samples (exit 3 under the default command limits):
    # the limits lifted, the test is about the paths
    (["tune", "freq", "{cfg}", "--wc", "10", "--pm", "60", "--spec-chatter", "100", "--spec-command-noise", "1e4"],
     ["tuned.toml", "tuned_pid.toml"]),
    (["tune", "relay", "{cfg}"], ["tuned.toml", "tuned_model.toml"])])
def test_tuned_configs_written_elsewhere_name_the_same_model_file(tmp_path, monkeypatch, user_config, command, files):
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "deep" / "B"
    assert main([c.format(cfg=user_config) for c in command] + ["--out", str(out)]) == 0
    for name in files:
        _names_the_users_model(out / name, user_config.parent / "model.toml")


def test_rebased_keeps_shipped_names_absolute_paths_and_missing_files(tmp_path):
    (tmp_path / "m.toml").write_text("")
    doc = {"experiment": {"model": "m.toml"}, "controller": {"Kp": [1.0]}}
    out = rebased(doc, tmp_path, tmp_path / "x" / "y")
    assert out["experiment"]["model"] == "../../m.toml" and doc["experiment"]["model"] == "m.toml"
    for model in ("rojas3dof", str(tmp_path / "m.toml"), "missing.toml"):
        same = {"experiment": {"model": model}}
        assert rebased(same, tmp_path, tmp_path / "x") is same


@pytest.mark.parametrize("command, module, report", [
    (["tune", "freq", "{cfg}", "--wc", "10", "--pm", "60"], "fopid.runtime.design.freq_report", "_config_report"),
    (["tune", "relay", "{cfg}"], "fopid.runtime.design.relay", "_report")])
def test_a_ctrl_c_before_the_report_leaves_no_tuned_config(tmp_path, monkeypatch, capsys, user_config, command, module,
                                                          report):
    # the trial: Ctrl-C while tune freq verified its design left tuned.toml and tuned_pid.toml whose headers
    # cite design.json, which did not exist; the tuned configs are now written after the report
    import importlib

    def interrupted(*args, **kw):
        raise KeyboardInterrupt

    monkeypatch.setattr(importlib.import_module(module), report, interrupted)
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "B"
    assert main([c.format(cfg=user_config) for c in command] + ["--out", str(out)]) == 130
    assert capsys.readouterr().err.count("\n") == 1
    assert not list(out.glob("tuned*.toml")) and not (out / "report.md").exists()
