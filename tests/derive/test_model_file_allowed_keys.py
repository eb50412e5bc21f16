"""A model file's unknown key lists the keys allowed there, as a config's does (issue 16, item 13)."""
from __future__ import annotations

from pathlib import Path

import pytest

from fopid.derive.sources.model_file import ModelError
from fopid.derive.model_reader import load

GOOD = (Path(__file__).resolve().parents[2] / "models" / "planar2.toml").read_text()


@pytest.mark.parametrize("edit, message", [
    (lambda s: s.replace('name = "planar2"', 'name = "planar2"\ncolour = "red"'),
     r"^model\.colour: unknown key; allowed: name, description, source, gravity, urdf$"),
    (lambda s: s.replace('inertia = { iyy = "I1", izz = "I1" }', 'inertia = { iyy = "I1", izz = "I1", iqq = 1 }'),
     r"^joints\[0\]\.link\.inertia\.iqq: unknown key; allowed: ixx, iyy, izz, ixy, ixz, iyz, idealized$"),
    (lambda s: s.replace('B_g = "B_g", L_arm = "L_arm" }', 'B_g = "B_g", L_arm = "L_arm", K_x = "n" }', 1),
     r"^joints\[0\]\.motor\.K_x: unknown key; allowed: n, R_a, K_m, K_b, K_A, J_m, B_m, J_g, B_g, L_arm$"),
])
def test_an_unknown_key_lists_the_allowed_ones(edit, message, tmp_path):
    f = tmp_path / "bad.toml"
    text = edit(GOOD)
    assert text != GOOD
    f.write_text(text)
    with pytest.raises(ModelError, match=message):
        load(f)
