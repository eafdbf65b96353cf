"""URDF files as robots: published arms (example-robot-data) and a test arm, checked
against Pinocchio loading the same file (buildModelFromUrdf, reduced by
buildReducedModel where joints are locked); and the URDF reader's refusals of hostile or
malformed files."""

from __future__ import annotations

import os
import subprocess
import sys
import warnings
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from eomgen import TableError, compile_model, derive_model
from eomgen.derive.errors import TableWarning
from eomgen.derive.tables.urdf import load_urdf, parse_urdf
from tests.conftest import REPO, rel

AXES = REPO / "tests" / "data" / "axes_arm.urdf"


def _erd(relative: str) -> Path:
    """A URDF of the example-robot-data package (PyPI; installed under cmeel.prefix), or
    a skip."""
    from importlib import metadata
    try:
        dist = metadata.distribution("example-robot-data")
    except metadata.PackageNotFoundError:
        pytest.skip("example-robot-data is not installed (pip install example-robot-data)")
    path = Path(dist.locate_file("cmeel.prefix/share/example-robot-data/robots")) / relative
    if not path.is_file():
        pytest.skip(f"example-robot-data has no {relative}")
    return path


# (file, tip, locked joints): the published arms and the test arm
ARMS = [
    ("double_pendulum_description/urdf/double_pendulum_continuous.urdf", None, None),
    ("ur_description/urdf/ur5_robot.urdf", "tool0", None),
    ("so_arm_description/urdf/so100.urdf", None, None),
    pytest.param("panda_description/urdf/panda.urdf", "panda_hand_tcp",
                 {"panda_finger_joint1": 0.02}, marks=pytest.mark.slow),
    pytest.param("z1_description/urdf/z1.urdf", None, None, marks=pytest.mark.slow),
    pytest.param("xarm_description/urdf/xarm7.urdf", None, None, marks=pytest.mark.slow),
    pytest.param("kinova_description/robots/kinova.urdf", "j2s6s200_end_effector", None,
                 marks=pytest.mark.slow),
    pytest.param("talos_data/robots/talos_left_arm.urdf", "gripper_left_base_link", None,
                 marks=pytest.mark.slow),
]


def _pinocchio(path: Path, robot, lock):
    """Pinocchio's own model of the file, reduced to the chain (the other joints locked at
    `lock` or 0), and the id of the tip's frame."""
    pin = pytest.importorskip("pinocchio")
    full = pin.buildModelFromUrdf(str(path))
    keep = {full.getJointId(link.name) for link in robot.links}
    qref = pin.neutral(full)
    for joint, value in (lock or {}).items():
        qref[full.joints[full.getJointId(joint)].idx_q] = value
    locked = [j for j in range(1, full.njoints) if j not in keep]
    model = pin.buildReducedModel(full, locked, qref) if locked else full
    model.gravity = pin.Motion(np.r_[0.0, 0.0, -9.81, 0.0, 0.0, 0.0])
    return pin, model, model.getFrameId(robot.source.rsplit(" to ", 1)[1])


def _configuration(pin, model, robot, q):
    """Pinocchio's q for ours: a continuous joint is (cos, sin) there."""
    out = np.zeros(model.nq)
    for i, link in enumerate(robot.links):
        j = model.joints[model.getJointId(link.name)]
        out[j.idx_q:j.idx_q + j.nq] = [np.cos(q[i]), np.sin(q[i])] if j.nq == 2 else [q[i]]
    return out


def _friction_from_the_file(path: Path, robot):
    """(damping, friction) per chain joint, read from the XML here (not by the reader)."""
    joints = {j.get("name"): j for j in ET.parse(path).getroot().findall("joint")}   # not <transmission>s
    out = []
    for link in robot.links:
        dyn = joints[link.name].find("dynamics")
        out.append((float(dyn.get("damping", 0)) if dyn is not None else 0.0,
                    float(dyn.get("friction", 0)) if dyn is not None else 0.0))
    return np.array(out).reshape(-1, 2)


def _check(path: Path, tip, lock, seed=0, symbolic_inertia=False):
    robot = load_urdf(path, tip=tip, lock=lock)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model = derive_model(robot, symbolic_inertia=symbolic_inertia)
        gen = compile_model(model, "numpy")
    pin, pm, frame = _pinocchio(path, robot, lock)
    data = pm.createData()
    extra = ()
    if symbolic_inertia:
        from eomgen.derive.core import inertia
        values = inertia.values(robot)
        extra = (np.array([values[p] for p in gen.param_names]),)
    B, Tc = _friction_from_the_file(path, robot).T
    rng = np.random.default_rng(seed)
    for _ in range(4):
        q, qd, qdd = rng.uniform(-1, 1, size=(3, robot.n))
        x = _configuration(pin, pm, robot, q)
        pin.forwardKinematics(pm, data, x)
        pin.updateFramePlacements(pm, data)
        assert rel(gen.fk(q, *extra), data.oMf[frame].homogeneous) < 1e-12
        J = pin.computeFrameJacobian(pm, data, x, frame, pin.LOCAL_WORLD_ALIGNED)
        assert rel(gen.jacobian(q, *extra), np.r_[J[3:], J[:3]]) < 1e-12     # ours [w; v]
        assert rel(gen.M(q, *extra), pin.crba(pm, data, x)) < 1e-12
        assert rel(gen.gravity(q, *extra), pin.computeGeneralizedGravity(pm, data, x)) < 1e-12
        friction = B * qd + Tc * np.sign(qd)
        assert rel(gen.friction(qd, *extra), friction) < 1e-12
        tau = pin.rnea(pm, data, x, qd, qdd)
        assert rel(gen.inverse_dynamics(q, qd, qdd, *extra), tau + friction) < 1e-12
        assert rel(gen.coriolis(q, qd, *extra) @ qd,
                   pin.nonLinearEffects(pm, data, x, qd) - pin.computeGeneralizedGravity(pm, data, x)) < 1e-12
        assert rel(gen.forward_dynamics(q, qd, tau + friction, *extra), qdd) < 1e-10
    return robot


@pytest.mark.pinocchio
@pytest.mark.parametrize("relative, tip, lock", ARMS)
def test_published_arms_equal_pinocchios_model_of_the_same_file(relative, tip, lock):
    _check(_erd(relative), tip, lock)


@pytest.mark.pinocchio
@pytest.mark.parametrize("lock", [None, {"finger_joint": 0.03}])
def test_axes_prismatic_continuous_fixed_and_locked(lock):
    """The test arm: axes along z, -y, x and a tilted one, a prismatic and a continuous
    joint, a sensor fixed off the chain, a finger locked at 0 and at 0.03 m, damping and
    friction, a TCP frame below the last joint."""
    robot = _check(AXES, "tcp", lock)
    assert robot.joint_types == "RRPR" and [link.name for link in robot.links] == ["j1", "j2", "j3", "j4"]
    assert robot.links[0].limits == (-2.5, 2.5) and robot.links[3].limits is None


@pytest.mark.pinocchio
def test_symbolic_inertia_on_a_urdf_chain():
    """--symbolic-inertia regroups the parameters through the URDF joints' origins (not DH
    constants): at the file's own values it is Pinocchio's model."""
    _check(AXES, "tcp", None, symbolic_inertia=True)


def test_cli_generates_and_checks_a_urdf(tmp_path):
    run = [sys.executable, "-m", "eomgen"]
    out = subprocess.run(run + ["check", str(AXES), "--tip", "tcp", "--lock", "finger_joint=0.01",
                                "--states", "3", "-q", "--backend", "numpy"],
                         cwd=REPO, capture_output=True, text=True)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "axes_arm (numpy):" in out.stdout
    texts = []
    for seed in ("0", "99"):
        subprocess.run(run + ["generate", str(AXES), "--tip", "tcp", "-o", str(tmp_path / seed),
                              "-q", "--backend", "numpy"], check=True, cwd=REPO,
                       capture_output=True, env={**os.environ, "PYTHONHASHSEED": seed})
        texts.append((tmp_path / seed / "axes_arm" / "axes_arm.py").read_bytes())
    assert texts[0] == texts[1] and b"from axes_arm.urdf" in texts[0][:800]
    for args, message in (
            ([str(AXES)], "several leaves; choose one: finger, sensor, tcp"),
            ([str(AXES), "--tip", "nowhere"], "no link 'nowhere'"),
            ([str(AXES), "--tip", "tcp", "--lock", "j2=0.1"], "'j2' is on the chain"),
            ([str(AXES), "--tip", "tcp", "--lock", "j9"], "expected JOINT=VALUE"),
            (["puma560", "--tip", "x"], "apply to URDF sources")):
        bad = subprocess.run(run + ["generate", *args, "-o", str(tmp_path / "bad")], cwd=REPO,
                             capture_output=True, text=True)
        assert bad.returncode == 2 and message in bad.stderr and bad.stderr.count("\n") == 1, bad.stderr
    assert not (tmp_path / "bad").exists()


GOOD = AXES.read_bytes()


@pytest.mark.parametrize("edit, message", [
    ((b'<?xml version="1.0"?>', b'<?xml version="1.0"?><!DOCTYPE r [<!ENTITY a "aaaa">]>'),
     "a DOCTYPE or ENTITY declaration"),
    ((b'<robot name="axes_arm">', b'<!DOCTYPE robot SYSTEM "file:///etc/passwd"><robot name="x">'),
     "a DOCTYPE or ENTITY declaration"),
    ((b'</robot>', b''), "not well-formed XML"),
    ((b'<?xml version="1.0"?>', b'<?xml version="1.0"?><robob/>'), "not well-formed XML"),
    ((b'<robot name="axes_arm">', b'<robob name="axes_arm"><robot/>'), "not well-formed XML"),
    ((b'<mass value="2.5"/>', b'<mass value="1e999"/>'), "<link l1> <inertial> <mass> value"),
    ((b'<mass value="2.5"/>', b'<mass value="nan"/>'), "expected 1 number, got 'nan'"),
    ((b'<mass value="2.5"/>', b'<mass value="-2.5"/>'), "expected a mass >= 0 kg"),
    ((b'<axis xyz="0 -1 0"/>', b'<axis xyz="0 0 0"/>'), "<joint j2> <axis> xyz': expected a nonzero axis"),
    ((b'<axis xyz="0 -1 0"/>', b'<axis xyz="0 -1"/>'), "expected 3 numbers"),
    ((b'rpy="0.2 -0.1 0.4"', b'rpy="0.2 -0.1 0x10"'), "expected 3 numbers"),
    ((b'ixx="0.02"', b'ixx="-0.02"'), "positive semidefinite"),
    ((b'name="j2" type="revolute"', b'name="j2" type="floating"'), "a floating joint on the chain"),
    ((b'<child link="l2"/>', b'<child link="l9"/>'), "expected links defined in the file"),
    ((b'<parent link="world"/><child link="pedestal"/>', b'<parent link="tcp"/><child link="pedestal"/>'),
     r"links not connected to the root 'world' \(a cycle\?\): finger, l1, l2"),
    ((b'<link name="l2">', b'<link name="l1">'), "<link l1>': defined twice"),
])
def test_hostile_and_malformed_files_are_one_line_errors(edit, message):
    old, new = edit
    assert old in GOOD
    with pytest.raises(TableError, match=message) as info:
        parse_urdf(GOOD.replace(old, new, 1), "arm.urdf", tip="tcp")
    assert str(info.value).startswith("arm.urdf") and "\n" not in str(info.value)


def test_mimic_on_the_chain_and_size_caps():
    mimic = GOOD.replace(b'<axis xyz="0 -1 0"/>', b'<axis xyz="0 -1 0"/><mimic joint="j1"/>')
    with pytest.raises(TableError, match="a mimic joint on the chain"):
        parse_urdf(mimic, "arm.urdf", tip="tcp")
    from eomgen.derive.tables import urdf
    with pytest.raises(TableError, match="bytes; a URDF may have at most"):
        parse_urdf(b" " * (urdf.MAX_URDF_BYTES + 1), "big.urdf")
    many = b"<robot>" + b"<link name='a'/>" * (urdf.MAX_ELEMENTS + 1) + b"</robot>"
    with pytest.raises(TableError, match="elements"):
        parse_urdf(many, "many.urdf")


def _chain(fixed_above: int = 0, fixed_below: int = 0, cycle: bool = False) -> bytes:
    """A small URDF: a root, `fixed_above` fixed links before a revolute joint, then
    `fixed_below` fixed links hanging off the moving link (off the tip t)."""
    parts = ['<robot name="gen"><link name="root"/>']
    prev = "root"
    for i in range(fixed_above):
        parts.append(f'<link name="a{i}"/><joint name="ja{i}" type="fixed"><parent link="{prev}"/>'
                     f'<child link="a{i}"/><origin xyz="0 0 0.01" rpy="0.3 0 0"/></joint>')
        prev = f"a{i}"
    parts.append('<link name="l1"><inertial><origin xyz="0.1 0 0"/><mass value="1"/>'
                 '<inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>'
                 f'<joint name="j1" type="revolute"><parent link="{prev}"/><child link="l1"/>'
                 '<axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="1" velocity="1"/>'
                 '</joint><link name="t"/>'
                 '<joint name="jt" type="fixed"><parent link="l1"/><child link="t"/></joint>')
    prev = "l1"
    for i in range(fixed_below):
        parts.append(f'<link name="b{i}"><inertial><mass value="0.001"/></inertial></link>'
                     f'<joint name="jb{i}" type="fixed"><parent link="{prev}"/><child link="b{i}"/>'
                     '<origin xyz="0.001 0 0"/></joint>')
        prev = f"b{i}"
    if cycle:
        parts.append('<link name="c1"/><link name="c2"/>'
                     '<joint name="jc1" type="fixed"><parent link="c1"/><child link="c2"/></joint>'
                     '<joint name="jc2" type="fixed"><parent link="c2"/><child link="c1"/></joint>')
    return ("".join(parts) + "</robot>").encode()


def test_review_findings_stay_fixed():
    """A cycle below --base, a deep fixed subtree (no recursion), UTF-16 and foreign
    encodings, a lock on a fixed joint: one-line TableErrors or right answers, quickly."""
    with pytest.raises(TableError, match="reached twice"):
        parse_urdf(_chain(cycle=True), "c.urdf", base="c1")
    deep = parse_urdf(_chain(fixed_below=3000), "deep.urdf", tip="t")
    assert float(deep.links[0].mass) == pytest.approx(1 + 3.0)
    utf16 = _chain().decode().replace("<robot", '<?xml version="1.0" encoding="UTF-16"?><robot')
    with pytest.raises(TableError, match="not UTF-8 text"):
        parse_urdf(utf16.encode("utf-16"), "u.urdf", tip="t")
    with pytest.raises(TableError, match="declares the encoding 'x-bogus'"):
        parse_urdf(b'<?xml version="1.0" encoding="x-bogus"?>' + _chain(), "e.urdf", tip="t")
    with pytest.raises(TableError, match="'jt' is a fixed joint; only moving joints can be locked"):
        parse_urdf(_chain(), "l.urdf", tip="t", lock={"jt": 0.1})


@pytest.mark.pinocchio
def test_a_base_below_fixed_joints_keeps_the_world():
    """--base below fixed joints of the root: its placement becomes the Robot's base, so
    fk and gravity are those of the whole file (Pinocchio's, from the root); a moving
    joint above --base is refused."""
    pin = pytest.importorskip("pinocchio")
    raw = _chain(fixed_above=3)
    whole = parse_urdf(raw, "w.urdf", tip="t")
    based = parse_urdf(raw, "w.urdf", base="a2", tip="t")
    gw = compile_model(derive_model(whole), "numpy")
    gb = compile_model(derive_model(based), "numpy")
    model = pin.buildModelFromXML(raw.decode())
    data = model.createData()
    for q in (np.array([0.4]), np.array([-1.1])):
        g = pin.computeGeneralizedGravity(model, data, q)
        assert rel(gb.gravity(q), g) < 1e-12 and rel(gw.gravity(q), g) < 1e-12
        assert rel(gb.fk(q), gw.fk(q)) < 1e-12
    moving = raw.replace(b'name="ja1" type="fixed"', b'name="ja1" type="continuous"')
    with pytest.raises(TableError, match="'ja1' between the root and 'a2' moves"):
        parse_urdf(moving, "m.urdf", base="a2", tip="t")


def test_second_review_findings_stay_fixed(tmp_path):
    """A finger locked far out (its moved inertia overflows), robot names that are
    reserved or a module's, digits of other scripts: one-line TableErrors; --lock and
    --q take joint values up to 1e6 only."""
    with pytest.raises(TableError, match=r"<joint j4>': the inertia of what moves with it .* "
                                         r"out of range"):
        parse_urdf(GOOD, "arm.urdf", tip="tcp", lock={"finger_joint": 1e200})
    assert parse_urdf(GOOD, "arm.urdf", tip="tcp", lock={"finger_joint": 1e6}).n == 4
    for name, why in (("if", "is reserved"), ("typing", "is the name of a Python module"),
                      ("scipy", "is the name of a Python module")):
        named = GOOD.replace(b'<robot name="axes_arm">', f'<robot name="{name}">'.encode())
        with pytest.raises(TableError, match=f"<robot> name': '{name}' \\(from the URDF\\) {why}"):
            parse_urdf(named, "arm.urdf", tip="tcp")
    bengali = GOOD.replace(b'<mass value="2.5"/>', '<mass value="\u09e8.5"/>'.encode())
    with pytest.raises(TableError, match="expected 1 number"):
        parse_urdf(bengali, "arm.urdf", tip="tcp")
    inverted = GOOD.replace(b'lower="-2.5" upper="2.5"', b'lower="2.5" upper="-2.5"')
    assert inverted != GOOD
    with pytest.warns(TableWarning, match="lower 2.5 is not below upper -2.5; the joint is "
                                          "taken as unlimited"):
        assert parse_urdf(inverted, "arm.urdf", tip="tcp").links[0].limits is None
    path = tmp_path / "arm.urdf"
    path.write_bytes(GOOD)
    for option in (["--lock", "finger_joint=1e300"], ["--lock", "finger_joint=2e6"]):
        run = subprocess.run([sys.executable, "-m", "eomgen", "show", str(path), "--tip", "tcp",
                              *option, "-q"], capture_output=True, text=True)
        assert run.returncode == 2 and run.stderr.count("\n") == 1, run.stderr
        assert "--lock: expected numbers of magnitude at most 1e+06" in run.stderr
