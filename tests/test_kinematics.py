"""Tests of the batched kinematics engine; truth from Pinocchio and explicit column deletion."""

from __future__ import annotations

import ast
import importlib
import importlib.metadata
import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fta.kinematics import Chain, UnsupportedChain
from fta.kinematics.engine import jacobians, locked_ratio, positions
from fta.kinematics.layout import KERNEL_BLOCK
from fta.kinematics.logexp import EXP_RANGE, exp_array, log_array
from fta.kinematics.trig import sincos_array

ROBOTS = importlib.metadata.distribution("example-robot-data").locate_file(
    "cmeel.prefix/share/example-robot-data/robots"
)
ARMS = {
    "panda": ("panda_description/urdf/panda.urdf", "panda_hand_tcp"),
    "ur3": ("ur_description/urdf/ur3_robot.urdf", "tool0"),
    "ur5": ("ur_description/urdf/ur5_robot.urdf", "tool0"),
    "ur10": ("ur_description/urdf/ur10_robot.urdf", "tool0"),
}
TOL = 1e-10
BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"


def load(name: str) -> tuple[pin.Model, int, Chain]:
    path, ee = ARMS[name]
    model = pin.buildModelFromUrdf(str(ROBOTS / path))
    fid = model.getFrameId(ee)
    return model, fid, Chain.from_model(model, fid)


@pytest.fixture(scope="module", params=sorted(ARMS))
def arm(request):
    return load(request.param)


@pytest.fixture(scope="module")
def panda():
    return load("panda")


@pytest.fixture(scope="module")
def ur5():
    return load("ur5")


def chain_joints(model: pin.Model, chain: Chain) -> list:
    return [model.joints[model.getJointId(name)] for name in chain.joint_names]


def sample(model: pin.Model, chain: Chain, count: int, seed: int = 0) -> np.ndarray:
    """Random joint coordinates within limits (continuous joints over [-pi, pi))."""
    rng = np.random.default_rng(seed)
    cols = []
    for jm in chain_joints(model, chain):
        if jm.nq == 2:
            cols.append(rng.uniform(-np.pi, np.pi, count))
        else:
            lo, hi = model.lowerPositionLimit[jm.idx_q], model.upperPositionLimit[jm.idx_q]
            cols.append(rng.uniform(max(lo, -7.0), min(hi, 7.0), count))
    return np.column_stack(cols)


def full_q(model: pin.Model, chain: Chain, theta_row: np.ndarray) -> np.ndarray:
    """Pinocchio configuration: chain joints from theta (cos/sin for continuous), others neutral."""
    q = pin.neutral(model)
    for jm, value in zip(chain_joints(model, chain), theta_row, strict=True):
        if jm.nq == 2:
            q[jm.idx_q : jm.idx_q + 2] = math.cos(value), math.sin(value)
        else:
            q[jm.idx_q] = value
    return q


def pinocchio_truth(model, fid, chain, theta):
    """(N, 3) ee positions and (N, 6, n) LOCAL_WORLD_ALIGNED Jacobians from Pinocchio."""
    data = model.createData()
    cols = [jm.idx_v for jm in chain_joints(model, chain)]
    pos, jac = [], []
    for row in theta:
        q = full_q(model, chain, row)
        pin.framesForwardKinematics(model, data, q)
        pos.append(data.oMf[fid].translation.copy())
        full = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
        jac.append(np.reshape(full, (6, model.nv))[:, cols])  # eigenpy returns (6,) if nv == 1
    return np.array(pos), np.array(jac)


def deleted_ratio(jac: np.ndarray, cols) -> float:
    """sqrt(det(Jp Jp^T)) / sqrt(det(J J^T)) by explicit column deletion."""
    jp = np.delete(jac, list(cols), axis=1)
    return math.sqrt(max(np.linalg.det(jp @ jp.T), 0.0)) / math.sqrt(np.linalg.det(jac @ jac.T))


def single_ratios(chain: Chain, theta: np.ndarray, rows=range(6), workers=None):
    """``(w (N,), ratio (N, n))``: manipulability and every single locked column's ratio."""
    w = locked_ratio(chain, theta, [], rows, workers=workers)[0]
    ratio = np.empty((len(theta), chain.n))
    for i in range(chain.n):
        wi, ratio[:, i] = locked_ratio(chain, theta, [i], rows, workers=workers)
        np.testing.assert_array_equal(wi, w)  # w does not depend on the locked set
    return w, ratio


def manipulability(chain: Chain, theta: np.ndarray, rows=range(6), *, workers=None):
    """Yoshikawa manipulability: ``w`` of an empty locked set."""
    return locked_ratio(chain, theta, [], rows, workers=workers)[0]


def assert_ratios_close(actual, expected, jac: np.ndarray) -> None:
    """Compare ratio^2: the lemma and the explicit determinant both lose ~eps cond(J)^2 in it."""
    tol = 1e-13 + 100 * np.finfo(float).eps * np.linalg.cond(jac) ** 2
    np.testing.assert_allclose(np.square(actual), np.square(expected), rtol=0, atol=tol)


# ---------------------------------------------------------------------------------------------
# Kinematics against Pinocchio.


def test_panda_chain_is_the_seven_arm_joints(panda):
    _, _, chain = panda
    assert chain.joint_names == tuple(f"panda_joint{i}" for i in range(1, 8))
    assert chain.n == 7
    assert chain.kinds.tolist() == [0] * 7
    np.testing.assert_allclose(np.linalg.norm(chain.axes, axis=1), 1.0)


def test_positions_match_pinocchio(arm):
    model, fid, chain = arm
    theta = sample(model, chain, 200, seed=1)
    pos, _ = pinocchio_truth(model, fid, chain, theta)
    np.testing.assert_allclose(positions(chain, theta), pos, rtol=0, atol=TOL)


def test_jacobians_match_pinocchio(arm):
    model, fid, chain = arm
    theta = sample(model, chain, 200, seed=2)
    _, jac = pinocchio_truth(model, fid, chain, theta)
    np.testing.assert_allclose(jacobians(chain, theta), jac, rtol=0, atol=TOL)
    np.testing.assert_allclose(
        jacobians(chain, theta, rows=[5, 0, 1]), jac[:, [5, 0, 1]], rtol=0, atol=TOL
    )


def test_large_angles_fall_back_to_libm_and_stay_exact(ur5):
    model, fid, chain = ur5
    theta = sample(model, chain, 70, seed=3)
    theta[::3, 1] += 2 * np.pi * 1e6  # beyond the polynomial's range reduction
    theta[1::3, 4] = 123456.789
    pos, jac = pinocchio_truth(model, fid, chain, theta)
    np.testing.assert_allclose(positions(chain, theta), pos, rtol=0, atol=1e-9)
    np.testing.assert_allclose(jacobians(chain, theta), jac, rtol=0, atol=1e-9)


def test_polynomial_sincos_matches_libm():
    rng = np.random.default_rng(4)
    x = np.concatenate(
        [
            rng.uniform(-7, 7, 100_000),
            rng.uniform(-9e4, 9e4, 10_000),
            np.arange(-64, 65) * (np.pi / 4),
            [0.0, -0.0, 1e-300],
        ]
    )
    s, c = np.empty_like(x), np.empty_like(x)
    sincos_array(x, s, c)
    assert np.abs(s - np.sin(x)).max() <= 2.3e-16
    assert np.abs(c - np.cos(x)).max() <= 2.3e-16


def _ulps(got, want):
    """|got - want| in units of the spacing of want (glibc's math.log/exp: the truth)."""
    return np.abs(got - want) / np.spacing(np.abs(want))


def test_polynomial_log_matches_libm_over_every_binade():
    """fdlibm's log to 1 ulp of glibc's (relative error <= 2.3e-16): the uniforms in (0, 1]
    the Box-Muller normal takes, every power of two and random values over all binades,
    around 1 (where log vanishes) and the reduction's sqrt(2)/2, sqrt(2) edges."""
    rng = np.random.default_rng(7)
    edges = np.array([2.0**-1022, 2.0**-53, 1 - 2.0**-53, 1.0, 1 + 2.0**-52,
                      np.finfo(float).max, math.sqrt(0.5), math.sqrt(2.0)])
    # their neighbours that are normal doubles (the domain): none below 2^-1022, above max
    near = np.concatenate([np.nextafter(edges[1:], 0.0), np.nextafter(np.delete(edges, 5), 3.0)])
    x = np.concatenate([rng.random(100_000), 2.0 ** rng.uniform(-1022, 1023, 100_000),
                        np.exp2(np.arange(-1022.0, 1024.0)), 1 + rng.uniform(-1e-6, 1e-6, 5000),
                        edges, near])
    out = np.empty_like(x)
    log_array(x, out)
    want = np.array([math.log(v) for v in x])
    assert np.all(out[x == 1.0] == 0.0)
    assert _ulps(out, want).max() <= 1.0


def test_polynomial_exp_matches_libm_over_its_range():
    """fdlibm's exp to 1 ulp of glibc's on |x| <= EXP_RANGE (the amplitude's [0, 1.5 ln 10]
    densely, tiny arguments of both signs, the ends)."""
    rng = np.random.default_rng(8)
    tiny = 10.0 ** rng.uniform(-300, 0, 20_000) * rng.choice([-1.0, 1.0], 20_000)
    x = np.concatenate([rng.uniform(-EXP_RANGE, EXP_RANGE, 100_000),
                        rng.uniform(0, 1.5 * math.log(10), 100_000), tiny,
                        [0.0, -0.0, EXP_RANGE, -EXP_RANGE, 1.5 * math.log(10)]])
    out = np.empty_like(x)
    exp_array(x, out)
    want = np.array([math.exp(v) for v in x])
    assert np.all(out[x == 0.0] == 1.0)
    assert _ulps(out, want).max() <= 1.0


# ---------------------------------------------------------------------------------------------
# Random serial URDF chains.


def _floats(lo, hi):
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False)


_vec = st.tuples(_floats(-1, 1), _floats(-1, 1), _floats(-1, 1))
_axes = st.one_of(
    st.sampled_from([(1, 0, 0), (0, 1, 0), (0, 0, 1), (-1, 0, 0), (0, -1, 0), (0, 0, -1)]),
    _vec.filter(lambda v: math.hypot(*v) > 0.2),
)


def _origin(draw) -> str:
    xyz = draw(st.tuples(_floats(-0.5, 0.5), _floats(-0.5, 0.5), _floats(-0.5, 0.5)))
    rpy = draw(st.tuples(_floats(-np.pi, np.pi), _floats(-np.pi, np.pi), _floats(-np.pi, np.pi)))
    return f'<origin xyz="{" ".join(map(repr, xyz))}" rpy="{" ".join(map(repr, rpy))}"/>'


@st.composite
def serial_urdf(draw) -> tuple[str, str]:
    """A random serial URDF (1-8 movable joints, fixed joints interleaved) and its ee link."""
    links = ['<link name="l0"/>']
    joints = []

    def add(kind: str, extra: str = "") -> None:
        parent, child = f"l{len(links) - 1}", f"l{len(links)}"
        links.append(f'<link name="{child}"/>')
        joints.append(
            f'<joint name="j{len(joints)}" type="{kind}"><parent link="{parent}"/>'
            f'<child link="{child}"/>{_origin(draw)}{extra}</joint>'
        )

    for _ in range(draw(st.integers(1, 8))):
        for _ in range(draw(st.integers(0, 2))):
            add("fixed")
        kind = draw(st.sampled_from(["revolute", "continuous", "prismatic"]))
        axis = draw(_axes)
        extra = f'<axis xyz="{" ".join(map(repr, axis))}"/>'
        if kind != "continuous":
            extra += '<limit lower="-3.0" upper="3.0" effort="1" velocity="1"/>'
        add(kind, extra)
    if draw(st.booleans()):
        add("fixed")  # tool frame
    xml = f'<robot name="random">{"".join(links)}{"".join(joints)}</robot>'
    return xml, f"l{len(links) - 1}"


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(urdf=serial_urdf(), seed=st.integers(0, 2**32 - 1))
def test_random_serial_chains_match_pinocchio(urdf, seed):
    xml, ee = urdf
    model = pin.buildModelFromXML(xml)
    fid = model.getFrameId(ee)
    chain = Chain.from_model(model, fid)
    assert chain.n == model.nv
    theta = sample(model, chain, 20, seed=seed % 2**32)
    pos, jac = pinocchio_truth(model, fid, chain, theta)
    np.testing.assert_allclose(positions(chain, theta), pos, rtol=0, atol=TOL)
    np.testing.assert_allclose(jacobians(chain, theta), jac, rtol=0, atol=TOL)


# ---------------------------------------------------------------------------------------------
# Manipulability and locked-column ratios against explicit deletion.


@pytest.mark.parametrize("rows", [range(6), (0, 1, 2)])
def test_single_failure_ratios_match_column_deletion(panda, rows):
    model, fid, chain = panda
    theta = sample(model, chain, 300, seed=5)
    _, jac = pinocchio_truth(model, fid, chain, theta)
    jac = jac[:, list(rows)]
    w, ratio = single_ratios(chain, theta, rows)
    assert w.shape == (300,) and ratio.shape == (300, 7)
    np.testing.assert_allclose(
        w, np.sqrt(np.linalg.det(jac @ jac.transpose(0, 2, 1))), rtol=1e-9, atol=0
    )
    for k in range(300):
        expected = [deleted_ratio(jac[k], [i]) for i in range(7)]
        assert_ratios_close(ratio[k], expected, jac[k])


def test_locked_ratio_matches_column_deletion(panda):
    model, fid, chain = panda
    theta = sample(model, chain, 200, seed=6)
    _, jac = pinocchio_truth(model, fid, chain, theta)
    w_none, none = locked_ratio(chain, theta, [])
    for passive in ([1, 4], [6, 0], [2]):
        w, ratio = locked_ratio(chain, theta, passive)
        np.testing.assert_array_equal(w, w_none)
        for k in range(200):
            assert_ratios_close(ratio[k], deleted_ratio(jac[k], passive), jac[k])
    np.testing.assert_array_equal(none, 1.0)


def test_translation_rows_two_passive_on_ur5(ur5):
    model, fid, chain = ur5
    theta = sample(model, chain, 100, seed=7)
    _, jac = pinocchio_truth(model, fid, chain, theta)
    jac = jac[:, :3]
    _, ratio = locked_ratio(chain, theta, [3, 5], rows=(0, 1, 2))
    for k in range(100):
        assert_ratios_close(ratio[k], deleted_ratio(jac[k], [3, 5]), jac[k])


def test_square_jacobian_loses_everything_with_one_column_deleted(ur5):
    model, _, chain = ur5
    theta = sample(model, chain, 100, seed=8)
    w, ratio = single_ratios(chain, theta)
    assert np.all(w > 0)
    np.testing.assert_array_equal(ratio, 0.0)


def test_singular_full_arm_gives_nan_never_inf(ur5):
    model, _, chain = ur5
    theta = sample(model, chain, 10, seed=9)
    theta[:, 2] = 0.0  # elbow stretched
    w, ratio = single_ratios(chain, theta)
    np.testing.assert_array_equal(w, 0.0)
    assert np.isnan(ratio).all()
    w, ratio = locked_ratio(chain, theta, [0, 4])
    np.testing.assert_array_equal(w, 0.0)
    assert np.isnan(ratio).all()
    # the ee position still moves in 3-D there (the wrist is offset): not singular
    w, ratio = single_ratios(chain, theta, rows=(0, 1, 2))
    assert np.all(w > 1e-3) and np.isfinite(ratio).all()


PLANAR3R = """<robot name="planar3r">
  <link name="base"/><link name="l1"/><link name="l2"/><link name="l3"/><link name="ee"/>
  <joint name="joint1" type="revolute"><parent link="base"/><child link="l1"/>
    <axis xyz="0 0 1"/><limit lower="-3.14159" upper="3.14159" effort="1" velocity="1"/></joint>
  <joint name="joint2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="0.3 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.14159" upper="3.14159" effort="1" velocity="1"/></joint>
  <joint name="joint3" type="revolute"><parent link="l2"/><child link="l3"/>
    <origin xyz="0.3 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.14159" upper="3.14159" effort="1" velocity="1"/></joint>
  <joint name="tip" type="fixed"><parent link="l3"/><child link="ee"/>
    <origin xyz="0.3 0 0"/></joint>
</robot>"""


def test_planar_arm_closed_form_and_stretched_singularity():
    model = pin.buildModelFromXML(PLANAR3R)
    chain = Chain.from_model(model, model.getFrameId("ee"))
    q = np.random.default_rng(10).uniform(-np.pi, np.pi, (50, 3))
    w, ratio = single_ratios(chain, q, rows=(0, 1))
    w23 = 0.09 * np.abs(np.sin(q[:, 2]))  # joint 1 deleted: the 2R arm l2, l3
    np.testing.assert_allclose(ratio[:, 0] * w, w23, rtol=0, atol=1e-12)
    stretched = np.zeros((3, 3))
    w, ratio = single_ratios(chain, stretched, rows=(0, 1))
    np.testing.assert_array_equal(w, 0.0)
    assert np.isnan(ratio).all() and not np.isinf(ratio).any()


# ---------------------------------------------------------------------------------------------
# Determinism, validation, unsupported joints.


def test_worker_count_and_batching_do_not_change_a_bit(panda):
    model, _, chain = panda
    theta = sample(model, chain, 10 * KERNEL_BLOCK + 37, seed=11)
    for fn in (positions, jacobians, manipulability):
        one, two = fn(chain, theta, workers=1), fn(chain, theta, workers=2)
        np.testing.assert_array_equal(one, two)
        np.testing.assert_array_equal(fn(chain, theta), one)
        np.testing.assert_array_equal(fn(chain, theta[5:9], workers=1), one[5:9])
    for one, two in zip(
        single_ratios(chain, theta, workers=1),
        single_ratios(chain, theta, workers=2),
        strict=True,
    ):
        np.testing.assert_array_equal(one, two)
    for one, two in zip(
        locked_ratio(chain, theta, [0, 3], workers=1),
        locked_ratio(chain, theta[::-1], [0, 3], workers=2),
        strict=True,
    ):
        np.testing.assert_array_equal(one, two[::-1])


def test_streaming_blocks_concatenate_to_the_whole_batch(panda):
    model, _, chain = panda
    theta = sample(model, chain, 1000, seed=12)
    whole = single_ratios(chain, theta)
    parts = [single_ratios(chain, theta[start : start + 300]) for start in range(0, 1000, 300)]
    np.testing.assert_array_equal(np.concatenate([w for w, _ in parts]), whole[0])
    np.testing.assert_array_equal(np.concatenate([r for _, r in parts]), whole[1])


def test_empty_batch(panda):
    _, _, chain = panda
    empty = np.empty((0, 7))
    assert positions(chain, empty).shape == (0, 3)
    assert jacobians(chain, empty, rows=(0, 1)).shape == (0, 2, 7)
    w, ratio = locked_ratio(chain, empty, [2])
    assert w.shape == (0,) and ratio.shape == (0,)


def test_bad_theta_raises_value_error_naming_the_shape(panda):
    _, _, chain = panda
    with pytest.raises(
        ValueError,
        match=r"^theta must have shape \(N, 7\) for a 7-joint chain; "
        r"got shape \(10, 6\)$",
    ):
        positions(chain, np.zeros((10, 6)))
    with pytest.raises(ValueError, match=r"got shape \(7,\)$"):
        jacobians(chain, np.zeros(7))
    bad = np.zeros((4, 7))
    bad[2, 3] = np.nan
    with pytest.raises(ValueError, match=r"^theta of shape \(4, 7\) contains non-finite values$"):
        locked_ratio(chain, bad, [])
    with pytest.raises(
        ValueError,
        match=r"^rows must be distinct Jacobian rows in 0\.\.5; "
        r"got \[0, 0\]$",
    ):
        locked_ratio(chain, np.zeros((1, 7)), [], rows=[0, 0])
    with pytest.raises(
        ValueError,
        match=r"^passive must be distinct column indices in 0\.\.6; "
        r"got \[7\]$",
    ):
        locked_ratio(chain, np.zeros((1, 7)), [7])


def _two_joint_xml(middle: str) -> str:
    return f"""<robot name="r"><link name="a"/><link name="b"/><link name="c"/><link name="d"/>
      <joint name="base" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/>
        <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
      <joint name="odd" type="{middle}"><parent link="b"/><child link="c"/><axis xyz="0 0 1"/>
        </joint>
      <joint name="side" type="revolute"><parent link="a"/><child link="d"/><axis xyz="1 0 0"/>
        <limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>"""


@pytest.mark.parametrize(
    ("middle", "shortname", "nq", "nv"),
    [("floating", "JointModelFreeFlyer", 7, 6), ("planar", "JointModelPlanar", 4, 3)],
)
def test_unsupported_joint_in_chain_is_named(middle, shortname, nq, nv):
    model = pin.buildModelFromXML(_two_joint_xml(middle))
    with pytest.raises(UnsupportedChain) as info:
        Chain.from_model(model, model.getFrameId("c"))
    assert str(info.value) == (
        f"joint 'odd' has unsupported type {shortname} (nq={nq}, nv={nv}); "
        "supported: 1-dof revolute, continuous or prismatic"
    )
    # a frame whose chain avoids that joint is fine
    assert Chain.from_model(model, model.getFrameId("d")).joint_names == ("side",)


def test_frame_on_the_root_is_unsupported():
    model = pin.buildModelFromXML(_two_joint_xml("continuous"))
    with pytest.raises(UnsupportedChain, match="^frame 'a' is not moved by any joint$"):
        Chain.from_model(model, model.getFrameId("a"))


def test_benchmark_single_failure_kernel_matches_locked_ratio(panda, ur5, monkeypatch):
    """benchmarks/single_failure.py (one Cholesky, every column) agrees with fta's engine."""
    monkeypatch.syspath_prepend(str(BENCHMARKS))  # imported as bench_kernels.py does: one cache
    bench = importlib.import_module("single_failure")
    for (model, _, chain), stretched in ((panda, None), (ur5, 2)):
        theta = sample(model, chain, 300, seed=13)
        if stretched is not None:
            theta[:5, stretched] = 0.0  # singular: NaN ratios
        for rows in (range(6), (0, 1, 2)):
            w_ref, ratio_ref = single_ratios(chain, theta, rows)
            w, ratio = bench.single_failure_ratios(chain, theta, rows, workers=2)
            np.testing.assert_array_equal(w, w_ref)
            np.testing.assert_array_equal(bench.manipulability(chain, theta, rows), w_ref)
            np.testing.assert_allclose(ratio, ratio_ref, rtol=0, atol=1e-12)


def test_kinematics_never_imports_the_robot():
    """The arm layer sits above the kinematics: no import of fta.robot, not even for types."""
    for path in (Path(__file__).resolve().parents[1] / "fta" / "kinematics").glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                names = [f"{node.module}.{alias.name}" for alias in node.names]
            else:
                continue
            assert not [n for n in names if n.startswith("fta.robot")], (path.name, names)


def test_kernels_keep_to_the_process_s_thread_setting(panda, monkeypatch):
    """A table worker sets numba to its share of the cores (one thread with two workers on two
    cores); a kernel call without ``workers`` must keep to that setting, not reset it to every
    core (two workers then ran two threads each: the many small calls of the boundary descents
    spent several times their CPU waiting at the kernels' barriers)."""
    import numba

    from fta.kinematics import engine

    _, _, chain = panda
    theta = np.zeros((3 * KERNEL_BLOCK, 7))
    asked: list[int] = []
    real = engine.numba.set_num_threads
    monkeypatch.setattr(engine.numba, "set_num_threads", lambda n: (asked.append(n), real(n)))
    previous = numba.get_num_threads()
    real(1)
    try:
        positions(chain, theta)
        jacobians(chain, theta)
    finally:
        real(previous)
    assert asked and set(asked) == {1}
    asked.clear()
    positions(chain, theta, workers=1)
    assert asked[0] == 1
