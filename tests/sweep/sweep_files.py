"""Small base configs and sweep files for the sweep tests."""
from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def base_config(tmp_path, duration=0.3, name="base.toml", extra=""):
    text = (ROOT / "configs" / "rojas_fopd_feedback.toml").read_text().replace("duration = 3.0", f"duration = {duration}")
    (tmp_path / name).write_text(text + extra)
    return tmp_path / name


def sweep_file(tmp_path, body, base="base.toml", name="s.toml"):
    (tmp_path / name).write_text(f'[sweep]\nbase = "{base}"\n' + body)
    return tmp_path / name
