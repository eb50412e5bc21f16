"""Models as inputs: model files and URDFs derived for any serial chain.

References: the paper-specific derivation of fopid.derive.symbolic.manipulator (regression of the
3-DOF model), SymPy expressions of the generic chain evaluated with mpmath at 30 digits,
physical laws (M symmetric positive definite, dM/dt - 2C skew-symmetric, energy
conservation of the lossless plant step, dissipation with damping), and Pinocchio (an
independent rigid-body library) on URDFs: the paper's manipulator and the planar arm
written as URDFs here from their parameters, the shipped six-joint arm, and the UR5 of
example-robot-data (a published robot description).
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import mpmath
import numpy as np
import pytest
import sympy as sp

from fopid.derive.symbolic.chain import ChainModel
from fopid.derive.sources.model_file import ModelError
from fopid.derive.model_reader import load
from fopid.generated import manipulator
from fopid.runtime import load_model

ROOT = Path(__file__).resolve().parents[2]
MODELS = ROOT / "models"
SHIPPED = ("rojas3dof", "lino_servo", "planar2", "arm6")
rng = np.random.default_rng(20261214)


def ur5_urdf() -> Path | None:
    """The UR5 of example-robot-data (installed under site-packages/cmeel.prefix), if present."""
    for base in map(Path, sys.path):
        p = base / "cmeel.prefix/share/example-robot-data/robots/ur_description/urdf/ur5_robot.urdf"
        if p.is_file():
            return p
    return None


# --- the 3-DOF regression ---------------------------------------------------------------------

def test_rojas3dof_model_file_reproduces_the_paper_derivation():
    r = load_model("rojas3dof")
    assert r.joint_names == ("base", "arm", "forearm") and r.n_joints == 3 and r.input_unit == "V"
    worst = 0.0
    for _ in range(300):
        q, qd, qdd = rng.uniform(-3, 3, 3), rng.uniform(-5, 5, 3), rng.uniform(-20, 20, 3)
        u = rng.uniform(-10, 10, 3)
        x, xi = np.r_[q, qd], np.r_[q, qd, rng.uniform(-2, 2, 3)]
        p = {"n": rng.uniform(20, 100), "m3": rng.uniform(0.1, 1.0), "K_b": rng.uniform(0.0, 0.1)}
        pairs = [(r.mass_matrix(q, p), manipulator.mass_matrix(q, p)),
                 (r.coriolis_matrix(q, qd, p), manipulator.coriolis_matrix(q, qd, p)),
                 (r.gravity_vector(q, p), manipulator.gravity_vector(q, p)),
                 (r.forward_dynamics(q, qd, u, p), manipulator.forward_dynamics(q, qd, u, p)),
                 (r.inverse_dynamics(q, qd, qdd, p), manipulator.inverse_dynamics(q, qd, qdd, p)),
                 (np.array(r.energy(q, qd, p)), np.array(manipulator.energy(q, qd, p))),
                 (r.state_jacobians(x, u, p)[0], manipulator.state_jacobians(x, u, p)[0]),
                 (r.state_derivative(xi, u, p, inductance=True), manipulator.state_derivative(xi, u, p, inductance=True)),
                 (r.plant_step(x, u, 1e-3, 10, p), manipulator.plant_step(x, u, 1e-3, 10, p))]
        for a, b in pairs:
            worst = max(worst, float(np.abs(a - b).max() / max(np.abs(b).max(), 1e-300)))
        np.testing.assert_allclose(r.voltage_scale(p), manipulator.voltage_scale(p), rtol=1e-15)
    assert worst <= 1e-12


# --- SymPy equivalence (mpmath at 30 digits) --------------------------------------------------

@pytest.mark.parametrize("name", ["planar2", "lino_servo", "rojas3dof"])
def test_generated_functions_equal_the_symbolic_chain(name):
    desc = load(MODELS / f"{name}.toml")
    cm = ChainModel(desc)
    gen = load_model(name)
    syms = [p.symbol for p in desc.parameters]
    args = list(cm.q) + list(cm.qd) + syms
    with mpmath.workdps(30):
        f_M = sp.lambdify(args, list(cm.mass_matrix), modules="mpmath")
        f_P = sp.lambdify(args, list(cm.coriolis_matrix), modules="mpmath")
        f_d = sp.lambdify(args, list(cm.gravity_vector), modules="mpmath")
        for _ in range(20):
            q, qd = rng.uniform(-3, 3, cm.n), rng.uniform(-4, 4, cm.n)
            pv = np.array([float(p.value) for p in desc.parameters]) * rng.uniform(0.8, 1.25, len(syms))
            vals = [mpmath.mpf(float(v)) for v in (*q, *qd, *pv)]
            for fn, got in ((f_M, gen.mass_matrix(q, pv)), (f_P, gen.coriolis_matrix(q, qd, pv)),
                            (f_d, gen.gravity_vector(q, pv))):
                ref = np.array([float(v) for v in fn(*vals)])
                scale = max(np.abs(ref).max(), 1e-300)
                assert np.abs(got.reshape(-1) - ref).max() / scale <= 1e-12
            # forward dynamics: the exact solve of M qdd = u - P qd - d
            u = rng.uniform(-5, 5, cm.n)
            M = mpmath.matrix(cm.n, cm.n, )
            Mv, Pv, dv = f_M(*vals), f_P(*vals), f_d(*vals)
            for i in range(cm.n):
                for j in range(cm.n):
                    M[i, j] = Mv[i * cm.n + j]
            rhs = mpmath.matrix([mpmath.mpf(float(u[i])) - sum(Pv[i * cm.n + j] * mpmath.mpf(float(qd[j]))
                                                              for j in range(cm.n)) - dv[i] for i in range(cm.n)])
            ref = np.array([float(v) for v in mpmath.lu_solve(M, rhs)])
            got = gen.forward_dynamics(q, qd, u, pv)
            assert np.abs(got - ref).max() / max(np.abs(ref).max(), 1e-300) <= 1e-11


# --- physical laws, every shipped model ---------------------------------------------------------

@pytest.mark.parametrize("name", SHIPPED)
def test_mass_matrix_spd_and_skew_symmetry(name):
    m = load_model(name)
    n = m.n_joints
    for _ in range(20):
        q, qd = rng.uniform(-3, 3, n), rng.uniform(-3, 3, n)
        # each row of eq. 48 is in volts of its own motor: back to torques, M is symmetric
        M = m.mass_matrix(q) / m.voltage_scale()[:, None]
        np.testing.assert_allclose(M, M.T, rtol=0, atol=1e-13 * np.abs(M).max())
        assert np.linalg.eigvalsh(M).min() > 0
        # dM/dt by a central difference along qd; N = dM/dt - 2 C must be skew (torque form: C from P - D)
        h = 1e-6
        dM = (m.mass_matrix(q + h * qd) - m.mass_matrix(q - h * qd)) / (2 * h)
        P, P0 = m.coriolis_matrix(q, qd), m.coriolis_matrix(q, np.zeros(n))
        s = m.voltage_scale()[:, None]
        N = dM / s - 2 * (P - P0) / s   # rows back in N m: the scale is per row
        assert np.abs(N + N.T).max() <= 1e-6 * max(1.0, np.abs(dM / s).max())


@pytest.mark.parametrize("name, lossless", [("rojas3dof", {"B_m": 0.0, "B_g": 0.0, "K_b": 0.0}),
                                            ("planar2", {"B_m": 0.0, "B_g": 0.0, "K_b": 0.0})])
def test_lossless_plant_step_conserves_energy(name, lossless):
    """(The servo of paper 002 has no lossless variant: its friction 1/K_E cannot vanish.)"""
    m = load_model(name)
    p = m.parameters(**lossless)
    x = np.r_[rng.uniform(-1, 1, m.n_joints), rng.uniform(-2, 2, m.n_joints)]
    E0 = sum(m.energy(x[:m.n_joints], x[m.n_joints:], p))
    for _ in range(2000):
        x = m.plant_step(x, np.zeros(m.n_joints), 1e-3, 10, p)
    E1 = sum(m.energy(x[:m.n_joints], x[m.n_joints:], p))
    assert abs(E1 - E0) <= 1e-9 * max(1.0, abs(E0))


def test_damped_arm_dissipates_energy_with_no_input():
    m = load_model("arm6")
    x = np.r_[rng.uniform(-1, 1, 6), rng.uniform(-1, 1, 6)]
    E = [sum(m.energy(x[:6], x[6:]))]
    for _ in range(300):
        x = m.plant_step(x, np.zeros(6), 1e-3, 10)
        E.append(sum(m.energy(x[:6], x[6:])))
    assert np.all(np.diff(E) <= 1e-12) and E[-1] < E[0]


# --- Pinocchio cross-check --------------------------------------------------------------------

pin = pytest.importorskip("pinocchio")


def _reflected_inertia(model_file: Path) -> np.ndarray:
    """diag(n^2 J_m + J_g) [kg m^2] of each joint's motor and gearbox (docs/models.md), from the
    model file's motor table and parameter values: what the rotors add to M_link, computed
    without the derived dynamics."""
    d = load(model_file)
    values = {d.symbols[p.name]: p.value for p in d.parameters}
    out = [0.0 if j.motor is None else float(sp.sympify(j.motor.n ** 2 * j.motor.J_m + j.motor.J_g).subs(values))
           for j in d.joints]
    return np.diag(out)


def _pin_compare(urdf_text_or_path, ours, rotor, T=None, n_checks=25, motors=True):
    """Ours vs Pinocchio: M, C qd + g and forward dynamics, with q_rel = T q; ``rotor`` the reflected
    motor and gear inertia (from the model file), the damping and the voltage scale our model's."""
    if isinstance(urdf_text_or_path, Path):
        model = pin.buildModelFromUrdf(str(urdf_text_or_path))
    else:
        model = pin.buildModelFromXML(urdf_text_or_path)
    data = model.createData()
    n = ours.n_joints
    T = np.eye(n) if T is None else T
    s = ours.voltage_scale()
    worst = {}
    for _ in range(n_checks):
        q, qd, u = rng.uniform(-3, 3, n), rng.uniform(-2, 2, n), rng.uniform(-5, 5, n)
        qr, qdr = T @ q, T @ qd
        Mr = pin.crba(model, data, qr)
        Mr = np.triu(Mr) + np.triu(Mr, 1).T
        M_link = T.T @ Mr @ T
        h_link = T.T @ pin.nonLinearEffects(model, data, qr, qdr)
        M = ours.mass_matrix(q) / s[:, None]
        D = np.diag(np.diag(ours.coriolis_matrix(q, np.zeros(n)) / s[:, None]))  # P(q, 0): the damping
        Cqd_g = (ours.coriolis_matrix(q, qd) @ qd + ours.gravity_vector(q)) / s - D @ qd
        acc = np.linalg.solve(M_link + rotor, u / s - h_link - D @ qd)
        for k, (a, b) in {"M": (M - rotor, M_link), "h": (Cqd_g, h_link),
                          "fd": (ours.forward_dynamics(q, qd, u), acc)}.items():
            worst[k] = max(worst.get(k, 0.0), float(np.abs(a - b).max() / max(np.abs(b).max(), 1e-300)))
    assert all(v <= 1e-10 for v in worst.values()), worst
    if not motors:
        assert np.allclose(s, 1.0)


def _urdf(name, links, joints) -> str:
    out = [f'<robot name="{name}">', '<link name="world"/>']
    for ln, m, c, I in links:
        out.append(f'<link name="{ln}"><inertial><origin xyz="{c[0]} {c[1]} {c[2]}"/><mass value="{m}"/>'
                   f'<inertia ixx="{I[0]}" iyy="{I[1]}" izz="{I[2]}" ixy="0" ixz="0" iyz="0"/></inertial></link>')
    for jn, parent, child, xyz, axis in joints:
        out.append(f'<joint name="{jn}" type="revolute"><parent link="{parent}"/><child link="{child}"/>'
                   f'<origin xyz="{xyz[0]} {xyz[1]} {xyz[2]}"/><axis xyz="{axis[0]} {axis[1]} {axis[2]}"/>'
                   '<limit lower="-10" upper="10" effort="1" velocity="1"/></joint>')
    return "\n".join(out + ["</robot>"])


def test_rojas3dof_against_pinocchio_on_the_paper_manipulator_as_a_urdf():
    P = {p.name: float(p.value) for p in load(MODELS / "rojas3dof.toml").parameters}
    text = _urdf("rojas", [("base", P["m1"], (0, 0, P["L1"]), (0, 0, P["J1"])),
                           ("arm", P["m2"], (0, 0, P["L2"]), (0, P["J2"], 0)),
                           ("forearm", P["m3"], (0, 0, P["L3"]), (0, P["J3"], 0))],
                 [("q1", "world", "base", (0, 0, 0), (0, 0, 1)),
                  ("q2", "base", "arm", (0, 0, P["b"] + P["d"] + P["d1"]), (0, 1, 0)),
                  ("q3", "arm", "forearm", (0, 0, P["L_a"]), (0, 1, 0))])
    T = np.array([[1, 0, 0], [0, 1, 0], [0, -1, 1]], dtype=float)  # q3 is measured from the vertical
    _pin_compare(text, load_model("rojas3dof"), _reflected_inertia(MODELS / "rojas3dof.toml"), T)


def test_planar2_against_pinocchio():
    P = {p.name: float(p.value) for p in load(MODELS / "planar2.toml").parameters}
    text = _urdf("planar2", [("l1", P["m1"], (P["c1"], 0, 0), (0, 0, P["I1"])),
                             ("l2", P["m2"], (P["c2"], 0, 0), (0, 0, P["I2"]))],
                 [("shoulder", "world", "l1", (0, 0, 0), (0, 0, 1)), ("elbow", "l1", "l2", (P["l1"], 0, 0), (0, 0, 1))])
    text = text.replace('<robot name="planar2">', '<robot name="planar2">')
    model = pin.buildModelFromXML(text)
    model.gravity.linear = np.array([0.0, -P["g"], 0.0])
    ours = load_model("planar2")
    rotor = _reflected_inertia(MODELS / "planar2.toml")
    data = model.createData()
    s = ours.voltage_scale()
    for _ in range(20):
        q, qd = rng.uniform(-3, 3, 2), rng.uniform(-2, 2, 2)
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        np.testing.assert_allclose(ours.mass_matrix(q) / s[:, None] - rotor, M, rtol=1e-12, atol=1e-14)
        D = np.diag(np.diag(ours.coriolis_matrix(q, np.zeros(2)) / s[:, None]))
        h = (ours.coriolis_matrix(q, qd) @ qd + ours.gravity_vector(q)) / s - D @ qd
        np.testing.assert_allclose(h, pin.nonLinearEffects(model, data, q, qd), rtol=1e-11, atol=1e-13)


def test_six_joint_arm_with_motors_against_pinocchio():
    # Pinocchio gives a continuous joint two configuration entries (cos, sin): read it as revolute
    text = ARM6.replace('type="continuous">', 'type="revolute">').replace(
        '<axis xyz="0 1 0"/>\n    <dynamics damping="0.02"',
        '<axis xyz="0 1 0"/>\n    <limit lower="-10" upper="10" effort="1" velocity="1"/>\n    <dynamics damping="0.02"')
    _pin_compare(text, load_model("arm6"), _reflected_inertia(MODELS / "arm6.toml"))


def _urdf_joints(joints) -> str:
    """A chain of links (mass 1.3 kg off every axis) on ``joints``: (type, origin xyz, rpy, axis)."""
    out = ['<robot name="axes">', '<link name="world"/>']
    for i, (kind, xyz, rpy, axis) in enumerate(joints):
        out.append(f'<link name="l{i}"><inertial><origin xyz="0.03 -0.02 0.11" rpy="0.3 0 0.2"/><mass value="1.3"/>'
                   '<inertia ixx="0.02" iyy="0.015" izz="0.01" ixy="0.001" ixz="0" iyz="-0.002"/></inertial></link>')
        out.append(f'<joint name="j{i}" type="{kind}"><parent link="{"world" if i == 0 else f"l{i - 1}"}"/>'
                   f'<child link="l{i}"/><origin xyz="{xyz}" rpy="{rpy}"/><axis xyz="{axis}"/>'
                   '<limit lower="-10" upper="10" effort="1" velocity="1"/></joint>')
    return "\n".join(out + ["</robot>"])


def test_urdf_rotations_of_quarter_turns_are_exact_and_small_angles_kept(tmp_path):
    # the parser's cos(pi/2) is 6.1e-17; the file means 0 (and a dense rotation costs operations)
    path = tmp_path / "axes.urdf"
    path.write_text(_urdf_joints([("revolute", "0 0 0.1", "0 1.5707963267948966 0", "0 1 0"),
                                  ("revolute", "0 0 0.2", "1e-6 0 0", "0 0 1")]))
    d = load(path)
    assert d.joints[0].rotation == sp.Matrix([[0, 0, 1], [0, 1, 0], [-1, 0, 0]])
    R = np.array(d.joints[1].rotation, dtype=float)
    np.testing.assert_allclose(R[2, 1], np.sin(1e-6), rtol=1e-12)  # a real small angle is not rounded away


def test_forward_dynamics_takes_one_sine_and_cosine_per_joint_angle():
    import casadi as ca

    from fopid.derive.generators.chain import ChainKernels

    ck = ChainKernels(ChainModel(load(MODELS / "arm6.toml")))
    f = ca.Function("fd", [ck.Q, ck.QD, ck.U, ck.p], [ck.forward(ck.gain * ck.U)])
    ops = [f.instruction_id(k) for k in range(f.n_instructions())]
    # pan turns about gravity's axis: M and the bias forces do not depend on its angle, the other five do
    assert (ops.count(ca.OP_SIN), ops.count(ca.OP_COS)) == (5, 5)


def test_general_and_negative_axes_and_a_prismatic_joint_against_pinocchio(tmp_path):
    import casadi as ca

    from fopid.derive.generators.chain import ChainKernels

    text = _urdf_joints([("revolute", "0 0 0.1", "0 0 0", "0 0 -1"), ("revolute", "0.1 0 0.2", "0.4 -0.2 0.1", "0 0.6 0.8"),
                         ("prismatic", "0 0.05 0.2", "0 0.3 0", "1 0 0"), ("revolute", "0 0 0.15", "0 0 0", "-1 0 0")])
    path = tmp_path / "axes.urdf"
    path.write_text(text)
    ck = ChainKernels(ChainModel(load(path)))
    f = ca.Function("fd", [ck.Q, ck.QD, ck.U, ck.p], [ck.forward(ck.U)])
    model = pin.buildModelFromXML(text)
    data = model.createData()
    for _ in range(20):
        q, qd, tau = rng.uniform(-3, 3, 4), rng.uniform(-2, 2, 4), rng.uniform(-5, 5, 4)
        q[2] = rng.uniform(-0.3, 0.3)
        np.testing.assert_allclose(np.array(f(q, qd, tau, [])).ravel(), pin.aba(model, data, q, qd, tau),
                                   rtol=1e-10, atol=1e-10)


@pytest.mark.slow
def test_published_ur5_against_pinocchio(tmp_path):
    urdf = ur5_urdf()
    if urdf is None:
        pytest.skip("example-robot-data is not installed (test extra)")
    r = subprocess.run([sys.executable, "-m", "fopid.derive", "--model", str(urdf), "--out", str(tmp_path)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    m = load_model(tmp_path)
    assert m.n_joints == 6 and m.input_unit == "N m"
    _pin_compare(urdf, m, np.zeros((6, 6)), motors=False)  # torque-driven: no motors, no rotors
    model = pin.buildModelFromUrdf(str(urdf))
    data = model.createData()
    q, qd, tau = rng.uniform(-3, 3, 6), rng.uniform(-2, 2, 6), rng.uniform(-20, 20, 6)
    np.testing.assert_allclose(m.forward_dynamics(q, qd, tau), pin.aba(model, data, q, qd, tau), rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(m.coriolis_matrix(q, qd), pin.computeCoriolisMatrix(model, data, q, qd),
                               rtol=1e-10, atol=1e-10)
    # --check detects drift
    (tmp_path / "ur5_robot_api.c").write_text("/* edited */\n")
    r = subprocess.run([sys.executable, "-m", "fopid.derive", "--model", str(urdf), "--out", str(tmp_path), "--check"],
                       capture_output=True, text=True)
    assert r.returncode == 1 and "ur5_robot_api.c" in r.stdout


# --- bad models ---------------------------------------------------------------------------------

GOOD = (MODELS / "planar2.toml").read_text()


@pytest.mark.parametrize("edit, message", [
    (lambda s: s.replace('name = "planar2"', 'name = "planar2"\ncolour = "red"'), r"model\.colour: unknown key"),
    (lambda s: s.replace('com = ["c1", 0, 0]', 'com = ["__import__(\'os\')", 0, 0]'),
     r"joints\[0\]\.link\.com\[0\]: call of '__import__' .* is not allowed; allowed: numbers"),
    (lambda s: s.replace('com = ["c2", 0, 0]', 'com = ["c9", 0, 0]'),
     r"joints\[1\]\.link\.com\[0\]: 'c9' in 'c9' is not a declared parameter"),
    (lambda s: s.replace('com = ["c2", 0, 0]', 'com = ["c2.real", 0, 0]'), r"Attribute in 'c2.real' is not allowed"),
    (lambda s: s.replace('m1 = { value = "1.2"', 'm1 = { value = "-1.2"'), r"parameters\.m1: -1\.2 kg is out of range; allowed: > 0 kg"),
    (lambda s: s.replace('axis = [0, 0, 1]\norigin', 'axis = [0, 0, 0]\norigin'), r"joints\[1\]\.axis: .* zero vector"),
    (lambda s: s.replace('[[joints]]\nname = "elbow"', '[[joints]]\nname = "shoulder"'), r"joints\[1\]\.name: 'shoulder' is used twice"),
    (lambda s: s.replace("mass = \"m1\"", "mass = true"), r"joints\[0\]\.link\.mass"),
    (lambda s: s + "\n[oops", r"is not valid TOML: "),
])
def test_bad_model_files_name_the_key(edit, message, tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text(edit(GOOD))
    with pytest.raises(ModelError, match=message):
        load(f)


def test_a_model_without_inertia_on_a_coordinate_is_refused(tmp_path):
    from fopid.derive.pipeline import derive_model

    text = GOOD.replace('link = { mass = "m2", com = ["c2", 0, 0], inertia = { iyy = "I2", izz = "I2" } }', "")
    text = text.replace('motor = { n = "n", R_a = "R_a", K_m = "K_m", K_b = "K_b", K_A = "K_A", J_m = "J_m", B_m = "B_m", '
                        'J_g = "J_g", B_g = "B_g", L_arm = "L_arm" }\n', "", 2)
    f = tmp_path / "flat.toml"
    f.write_text(text.replace("\n[[joints]]\nname = \"shoulder\"", "\n[[joints]]\nname = \"shoulder\""))
    with pytest.raises(ModelError, match=r"M\(q\) is not positive definite .* joint\(s\) elbow move no mass"):
        derive_model(f)


ARM6 = (MODELS / "arm6.urdf").read_text()


@pytest.mark.parametrize("edit, message", [
    (lambda s: s.replace('<joint name="pan" type="revolute">', '<joint name="pan" type="floating">'),
     r"joint 'pan': type 'floating' is not supported"),
    (lambda s: s.replace('<joint name="elbow" type="revolute">', '<joint name="elbow" type="revolute">\n    <mimic joint="lift"/>'),
     r"joint 'elbow': mimic joints are not supported"),
    (lambda s: s.replace("</robot>", '<link name="extra"/><joint name="side" type="revolute"><parent link="shoulder"/>'
                         '<child link="extra"/><axis xyz="1 0 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/>'
                         '</joint></robot>'), r"link 'shoulder' branches into 'lift', 'side'"),
    (lambda s: s.replace("</robot>", '<joint name="loop" type="fixed"><parent link="base_link"/><child link="wrist3"/>'
                         '</joint></robot>'), r"link 'wrist3' is the child of joints 'wrist_3', 'loop' \(a closed chain\)"),
])
def test_unsupported_urdf_elements_are_refused(edit, message, tmp_path):
    f = tmp_path / "arm.urdf"
    f.write_text(edit(ARM6))
    with pytest.raises(ModelError, match=message):
        load(f)


def test_motor_table_names_a_joint_of_the_urdf(tmp_path):
    (tmp_path / "arm6.urdf").write_text(ARM6)
    text = (MODELS / "arm6.toml").read_text().replace("[motors.wrist_3]", "[motors.wrist_9]")
    (tmp_path / "m.toml").write_text(text)
    with pytest.raises(ModelError, match=r"motors\.wrist_9: no moving joint of that name"):
        load(tmp_path / "m.toml")


@pytest.mark.slow
def test_load_model_from_a_model_file_derives_into_the_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("FOPID_CACHE_DIR", str(tmp_path / "cache"))
    f = tmp_path / "my_arm.toml"
    f.write_text(GOOD.replace('name = "planar2"', 'name = "my_arm"').replace('"0.30"', '"0.35"'))
    from fopid.runtime.sim.models import _load

    _load.cache_clear()
    m = load_model(f)
    assert m.MODEL_NAME == "my_arm" and m.DEFAULTS["l1"] == 0.35
    ref = load_model("planar2")
    q = np.array([0.3, -0.2])
    assert not np.allclose(m.mass_matrix(q), ref.mass_matrix(q))
    np.testing.assert_allclose(m.mass_matrix(q), ref.mass_matrix(q, {"l1": 0.35}), rtol=1e-13)


@pytest.mark.parametrize("tip_first", [True, False])
def test_ldlt_solve_of_either_pivot_order_against_numpy(tip_first):
    import casadi as ca

    from fopid.derive.generators.chain import ldlt_solve

    Ms, bs = ca.SX.sym("M", 6, 6), ca.SX.sym("b", 6)
    f = ca.Function("solve", [Ms, bs], [ldlt_solve(Ms, bs, tip_first)])
    for _ in range(20):
        A = rng.normal(size=(6, 6))
        M = A @ A.T + 0.1 * np.eye(6)
        b = rng.normal(size=6)
        np.testing.assert_allclose(np.array(f(M, b)).ravel(), np.linalg.solve(M, b), rtol=1e-9, atol=1e-11)
