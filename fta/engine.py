"""Batched kinematics engine: compiled (numba) kernels over many configurations of a serial chain.

The chain is read once from Pinocchio's model (joint placements, joint motion axes, ee frame
placement); the kernels then evaluate ee positions, ee frame Jacobians (``LOCAL_WORLD_ALIGNED``),
Yoshikawa manipulability and the manipulability ratios of locked (deleted) columns for an
``(N, n)`` array of joint coordinates.

Kernel layout: samples are processed in fixed blocks of ``BLOCK`` samples stored as structure of
arrays (``(k, BLOCK)`` scratch rows), so the inner loops run over samples and vectorize. Every
joint frame is rotated once, at load time, so that its motion axis is its local z axis; a joint
then costs one constant 3x3 product plus a z rotation (or z translation). ``sin``/``cos`` come
from a polynomial (fdlibm's minimax kernels after Cody-Waite reduction), which vectorizes where
libm calls do not. The last, partial block is padded, so every sample runs through the same
code: results do not depend on the batch, the block position or the number of workers.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numba
import numpy as np
import pinocchio as pin
from numba import njit, prange
from numpy.typing import NDArray

__all__ = [
    "BLOCK",
    "SINGULAR_TOL",
    "Chain",
    "UnsupportedChain",
    "iter_blocks",
    "jacobians",
    "locked_ratio",
    "manipulability",
    "positions",
    "single_failure_ratios",
]

BLOCK = 64
"""Samples per kernel block (structure-of-arrays width)."""

SINGULAR_TOL = 1e-10
r"""The full arm counts as singular where
:math:`\mathrm{tr}(G)\,\mathrm{tr}(G^{-1}) > 1/\mathrm{tol}`, :math:`G = J J^T` on the task rows.
That product bounds :math:`\mathrm{cond}(G) = \mathrm{cond}(J)^2` from above (and from below by
:math:`\mathrm{cond}(G)/m^2`), so configurations with :math:`\mathrm{cond}(J) \gtrsim 10^5` are
singular: forming :math:`G` squares the condition number, and beyond that the ratios would carry
errors above about :math:`10^{-6}`."""

REVOLUTE = 0
PRISMATIC = 1

# Pinocchio joint types accepted; the axis itself is read from the joint's motion subspace.
_REVOLUTE_TYPES = frozenset(
    {"JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned"}
)
_CONTINUOUS_TYPES = frozenset(
    {"JointModelRUBX", "JointModelRUBY", "JointModelRUBZ", "JointModelRevoluteUnboundedUnaligned"}
)
_PRISMATIC_TYPES = frozenset(
    {"JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned"}
)

_FASTMATH = {"contract"}  # FMA only: no reassociation, no finite-math assumptions
_TRIG_RANGE = 1e5  # beyond this |theta| the polynomial's range reduction hands over to libm


class UnsupportedChain(Exception):
    """The ee frame's supporting joints are not all 1-dof revolute, continuous or prismatic."""


@dataclass(frozen=True, eq=False)
class Chain:
    """Serial chain extracted from a ``pin.Model``: the joints supporting the ee frame, root to tip.

    Attributes:
        joint_names: Pinocchio joint names, root to tip.
        kinds: ``(n,)`` 0 = revolute (incl. continuous), 1 = prismatic.
        rotations: ``(n, 3, 3)`` placement of joint i's frame in joint i-1's frame.
        translations: ``(n, 3)`` matching translations.
        axes: ``(n, 3)`` unit motion axis in joint i's own frame.
        ee_rotation: ``(3, 3)`` ee frame placement in the last chain joint's frame.
        ee_translation: ``(3,)`` matching translation.
    """

    joint_names: tuple[str, ...]
    kinds: NDArray[np.int8]
    rotations: NDArray[np.float64]
    translations: NDArray[np.float64]
    axes: NDArray[np.float64]
    ee_rotation: NDArray[np.float64]
    ee_translation: NDArray[np.float64]

    @classmethod
    def from_model(cls, model: pin.Model, frame_id: int) -> Chain:
        """Extract the chain of joints that move frame ``frame_id``.

        Raises:
            UnsupportedChain: a supporting joint is not a 1-dof revolute, continuous or prismatic
                joint, or no joint moves the frame.
            ValueError: ``frame_id`` is not a frame of ``model``.
        """
        if not 0 <= frame_id < model.nframes:
            raise ValueError(f"frame id {frame_id} out of range; model has {model.nframes} frames")
        frame = model.frames[frame_id]
        support = list(model.supports[frame.parentJoint])[1:]  # drop the universe
        if not support:
            raise UnsupportedChain(f"frame '{frame.name}' is not moved by any joint")
        q0 = pin.neutral(model)
        names, kinds, axes = [], [], []
        for jid in support:
            kind, axis = _joint_axis(model, jid, q0)
            names.append(model.names[jid])
            kinds.append(kind)
            axes.append(axis)
        rotations = np.array([model.jointPlacements[j].rotation for j in support], dtype=np.float64)
        translations = np.array(
            [model.jointPlacements[j].translation for j in support], dtype=np.float64
        )
        return cls(
            joint_names=tuple(names),
            kinds=_frozen(np.array(kinds, dtype=np.int8)),
            rotations=_frozen(rotations.reshape(-1, 3, 3)),
            translations=_frozen(translations.reshape(-1, 3)),
            axes=_frozen(np.array(axes, dtype=np.float64).reshape(-1, 3)),
            ee_rotation=_frozen(np.array(frame.placement.rotation, dtype=np.float64)),
            ee_translation=_frozen(np.array(frame.placement.translation, dtype=np.float64)),
        )

    @property
    def n(self) -> int:
        """Number of joints in the chain."""
        return len(self.joint_names)


def _frozen(a: NDArray) -> NDArray:
    a = np.ascontiguousarray(a)
    a.setflags(write=False)
    return a


def _joint_axis(model: pin.Model, jid: int, q0: NDArray) -> tuple[int, NDArray]:
    """Kind and unit axis of joint ``jid`` from its motion subspace, checked against its motion."""
    jmodel = model.joints[jid]
    name, short = model.names[jid], jmodel.shortname()
    unsupported = UnsupportedChain(
        f"joint '{name}' has unsupported type {short} (nq={jmodel.nq}, nv={jmodel.nv}); "
        "supported: 1-dof revolute, continuous or prismatic"
    )
    if short in _REVOLUTE_TYPES or short in _PRISMATIC_TYPES:
        nq = 1
    elif short in _CONTINUOUS_TYPES:
        nq = 2
    else:
        raise unsupported
    if jmodel.nq != nq or jmodel.nv != 1:
        raise unsupported
    jdata = jmodel.createData()
    jmodel.calc(jdata, q0)
    s = np.array(jdata.S, dtype=np.float64).reshape(6)  # (linear, angular) in the joint frame
    lin, ang = np.linalg.norm(s[:3]), np.linalg.norm(s[3:])
    if lin < 1e-12 < ang:
        kind, axis = REVOLUTE, s[3:] / ang
    elif ang < 1e-12 < lin:
        kind, axis = PRISMATIC, s[:3] / lin
    else:
        raise unsupported
    # The joint must move as a pure rotation about / translation along that axis.
    value = 0.7
    q = q0.copy()
    if nq == 2:
        q[jmodel.idx_q : jmodel.idx_q + 2] = np.cos(value), np.sin(value)
    else:
        q[jmodel.idx_q] = q0[jmodel.idx_q] + value
    jmodel.calc(jdata, q)
    m = jdata.M
    if kind == REVOLUTE:
        ok = np.allclose(m.rotation, pin.exp3(axis * value), atol=1e-12) and np.allclose(
            m.translation, 0.0, atol=1e-12
        )
    else:
        ok = np.allclose(m.rotation, np.eye(3), atol=1e-12) and np.allclose(
            m.translation, axis * (q[jmodel.idx_q]), atol=1e-12
        )
    if not ok:
        raise unsupported
    return kind, axis


def _z_basis(u: NDArray) -> NDArray:
    """A rotation whose third column is the unit vector ``u`` (identity for +z)."""
    if u[0] == 0.0 and u[1] == 0.0:
        return np.eye(3) if u[2] > 0 else np.diag([1.0, -1.0, -1.0])
    h = np.array([1.0, 0.0, 0.0]) if abs(u[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = h - (h @ u) * u
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(u, x), u])


def _kernel_constants(chain: Chain) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """Placements in z-aligned joint frames: ``(kinds, rot (n, 9), trans (n, 3), ee_t (3,))``.

    With ``Q_i`` taking z to joint i's axis, ``R'_i = Q_{i-1}^T R_i Q_i`` and
    ``t'_i = Q_{i-1}^T t_i``; frame i (rotated by ``Q_i``) then moves about / along its own z.
    """
    cached = chain.__dict__.get("_constants")
    if cached is not None:
        return cached
    n = chain.n
    rot = np.empty((n, 3, 3))
    trans = np.empty((n, 3))
    prev = np.eye(3)
    for i in range(n):
        q = _z_basis(chain.axes[i])
        rot[i] = prev.T @ chain.rotations[i] @ q
        trans[i] = prev.T @ chain.translations[i]
        prev = q
    ee_t = prev.T @ chain.ee_translation
    constants = (
        np.ascontiguousarray(chain.kinds, dtype=np.int64),
        rot.reshape(n, 9),
        trans,
        np.ascontiguousarray(ee_t),
    )
    object.__setattr__(chain, "_constants", constants)
    return constants


# --------------------------------------------------------------------------------------------
# Polynomial sin/cos (fdlibm __kernel_sin/__kernel_cos minimax coefficients on [-pi/4, pi/4]).

_S1, _S2, _S3 = -1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04
_S4, _S5, _S6 = 2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10
_C1, _C2, _C3 = 4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05
_C4, _C5, _C6 = -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11
_INV_PIO2 = 6.36619772367581382433e-01
# pi/2 split in 33 + 33 + 53 bits (fdlibm pio2_1, pio2_2, pio2_3): k * _PIO2_1 is exact for
# |k| < 2**20.
_PIO2_1, _PIO2_2, _PIO2_3 = (
    1.57079632673412561417e00,
    6.07710050630396597660e-11,
    2.02226624871116645580e-21,
)
_ROUND = 6755399441055744.0  # 1.5 * 2**52: (x + _ROUND) - _ROUND rounds x to an integer


@njit(cache=True, fastmath=_FASTMATH, inline="always")
def _sincos(x):
    """(sin x, cos x) to about 1 ulp for |x| < _TRIG_RANGE."""
    k = (x * _INV_PIO2 + _ROUND) - _ROUND
    r = ((x - k * _PIO2_1) - k * _PIO2_2) - k * _PIO2_3
    z = r * r
    s = r + r * z * (_S1 + z * (_S2 + z * (_S3 + z * (_S4 + z * (_S5 + z * _S6)))))
    hz = 0.5 * z
    w = 1.0 - hz
    c = w + (
        ((1.0 - w) - hz) + z * z * (_C1 + z * (_C2 + z * (_C3 + z * (_C4 + z * (_C5 + z * _C6)))))
    )
    quadrant = np.int64(k) & 3
    if quadrant & 1:
        s, c = c, s
    if quadrant & 2:
        s = -s
    if (quadrant + 1) & 2:
        c = -c
    return s, c


@njit(cache=True, fastmath=_FASTMATH)
def _sincos_array(x, s, c):
    """Elementwise polynomial sin/cos of a 1-D array (exposed for tests)."""
    for i in range(x.shape[0]):
        s[i], c[i] = _sincos(x[i])


# --------------------------------------------------------------------------------------------
# Block kernels. Scratch arrays have the sample index last: (..., BLOCK).


@njit(cache=True, fastmath=_FASTMATH)
def _gather(theta, s0, cnt, th):
    """th[j, b] = theta[s0 + b, j], zero padding past the end."""
    n = theta.shape[1]
    for b in range(cnt):
        for j in range(n):
            th[j, b] = theta[s0 + b, j]
    for b in range(cnt, BLOCK):
        for j in range(n):
            th[j, b] = 0.0


@njit(cache=True, fastmath=_FASTMATH)
def _trig(th, kinds, sn, cs):
    n = th.shape[0]
    for j in range(n):
        if kinds[j] != REVOLUTE:
            continue
        big = 0
        for b in range(BLOCK):
            sn[j, b], cs[j, b] = _sincos(th[j, b])
            big += abs(th[j, b]) >= _TRIG_RANGE
        if big:
            for b in range(BLOCK):
                if abs(th[j, b]) >= _TRIG_RANGE:
                    sn[j, b] = np.sin(th[j, b])
                    cs[j, b] = np.cos(th[j, b])


@njit(cache=True, fastmath=_FASTMATH)
def _fk(th, sn, cs, kinds, rot, trans, ee_t, st, ee, jac, want_jac):
    """Forward kinematics of one block.

    st (12, BLOCK) scratch: rows 0-8 the frame rotation (row-major), 9-11 its origin.
    ee (3, BLOCK) out: ee origin. jac (6, n, BLOCK) out if want_jac: LOCAL_WORLD_ALIGNED columns.
    """
    n = th.shape[0]
    for j in range(n):
        p0, p1, p2 = rot[j, 0], rot[j, 1], rot[j, 2]
        p3, p4, p5 = rot[j, 3], rot[j, 4], rot[j, 5]
        p6, p7, p8 = rot[j, 6], rot[j, 7], rot[j, 8]
        t0, t1, t2 = trans[j, 0], trans[j, 1], trans[j, 2]
        # st <- st * (rot_j, trans_j): the joint frame before its own motion
        if j == 0:
            for b in range(BLOCK):
                st[0, b], st[1, b], st[2, b] = p0, p1, p2
                st[3, b], st[4, b], st[5, b] = p3, p4, p5
                st[6, b], st[7, b], st[8, b] = p6, p7, p8
                st[9, b], st[10, b], st[11, b] = t0, t1, t2
        else:
            for b in range(BLOCK):
                r0, r1, r2 = st[0, b], st[1, b], st[2, b]
                r3, r4, r5 = st[3, b], st[4, b], st[5, b]
                r6, r7, r8 = st[6, b], st[7, b], st[8, b]
                st[9, b] += r0 * t0 + r1 * t1 + r2 * t2
                st[10, b] += r3 * t0 + r4 * t1 + r5 * t2
                st[11, b] += r6 * t0 + r7 * t1 + r8 * t2
                st[0, b] = r0 * p0 + r1 * p3 + r2 * p6
                st[1, b] = r0 * p1 + r1 * p4 + r2 * p7
                st[2, b] = r0 * p2 + r1 * p5 + r2 * p8
                st[3, b] = r3 * p0 + r4 * p3 + r5 * p6
                st[4, b] = r3 * p1 + r4 * p4 + r5 * p7
                st[5, b] = r3 * p2 + r4 * p5 + r5 * p8
                st[6, b] = r6 * p0 + r7 * p3 + r8 * p6
                st[7, b] = r6 * p1 + r7 * p4 + r8 * p7
                st[8, b] = r6 * p2 + r7 * p5 + r8 * p8
        # column (st[2], st[5], st[8]) is the joint axis in world axes, st[9:12] its origin
        revolute = kinds[j] == REVOLUTE
        if want_jac:
            if revolute:
                # linear rows hold the joint origin until the ee position is known
                for b in range(BLOCK):
                    jac[0, j, b], jac[1, j, b], jac[2, j, b] = st[9, b], st[10, b], st[11, b]
                    jac[3, j, b], jac[4, j, b], jac[5, j, b] = st[2, b], st[5, b], st[8, b]
            else:
                for b in range(BLOCK):
                    jac[0, j, b], jac[1, j, b], jac[2, j, b] = st[2, b], st[5, b], st[8, b]
                    jac[3, j, b], jac[4, j, b], jac[5, j, b] = 0.0, 0.0, 0.0
        if revolute:
            for b in range(BLOCK):
                c, s = cs[j, b], sn[j, b]
                a0, a1, a3, a4, a6, a7 = st[0, b], st[1, b], st[3, b], st[4, b], st[6, b], st[7, b]
                st[0, b] = a0 * c + a1 * s
                st[1, b] = a1 * c - a0 * s
                st[3, b] = a3 * c + a4 * s
                st[4, b] = a4 * c - a3 * s
                st[6, b] = a6 * c + a7 * s
                st[7, b] = a7 * c - a6 * s
        else:
            for b in range(BLOCK):
                d = th[j, b]
                st[9, b] += st[2, b] * d
                st[10, b] += st[5, b] * d
                st[11, b] += st[8, b] * d
    e0, e1, e2 = ee_t[0], ee_t[1], ee_t[2]
    for b in range(BLOCK):
        ee[0, b] = st[9, b] + st[0, b] * e0 + st[1, b] * e1 + st[2, b] * e2
        ee[1, b] = st[10, b] + st[3, b] * e0 + st[4, b] * e1 + st[5, b] * e2
        ee[2, b] = st[11, b] + st[6, b] * e0 + st[7, b] * e1 + st[8, b] * e2
    if want_jac:
        for j in range(n):
            if kinds[j] != REVOLUTE:
                continue
            for b in range(BLOCK):
                d0 = ee[0, b] - jac[0, j, b]
                d1 = ee[1, b] - jac[1, j, b]
                d2 = ee[2, b] - jac[2, j, b]
                w0, w1, w2 = jac[3, j, b], jac[4, j, b], jac[5, j, b]
                jac[0, j, b] = w1 * d2 - w2 * d1
                jac[1, j, b] = w2 * d0 - w0 * d2
                jac[2, j, b] = w0 * d1 - w1 * d0


@njit(cache=True, fastmath=_FASTMATH)
def _cholesky(jac, rows, gram, chol, inv_diag, x, trace_inv, w, singular):
    """Cholesky of G = J_r J_r^T per sample; w = prod diag(L), 0 where singular.

    x (m, BLOCK), trace_inv (BLOCK,) scratch: columns of L^{-1}, tr(G^{-1}) = ||L^{-1}||_F^2.
    Loops keep the sample index innermost so that they vectorize.
    """
    m = rows.shape[0]
    n = jac.shape[1]
    for p in range(m):
        rp = rows[p]
        for q in range(p + 1):
            rq = rows[q]
            for b in range(BLOCK):
                gram[p, q, b] = jac[rp, 0, b] * jac[rq, 0, b]
            for j in range(1, n):
                for b in range(BLOCK):
                    gram[p, q, b] += jac[rp, j, b] * jac[rq, j, b]
    # Each loop writes one array: more arrays defeat LLVM's runtime alias checks (no SIMD).
    for k in range(m):
        for b in range(BLOCK):
            chol[k, k, b] = gram[k, k, b]
        for t in range(k):
            for b in range(BLOCK):
                chol[k, k, b] -= chol[k, t, b] * chol[k, t, b]
        for b in range(BLOCK):
            # a pivot this small already means tr(G) tr(G^-1) > 1e16; 0 marks the failure
            piv = chol[k, k, b]
            chol[k, k, b] = np.sqrt(piv) if piv > 1e-16 * gram[k, k, b] else 0.0
        for b in range(BLOCK):
            d = chol[k, k, b]
            inv_diag[k, b] = 1.0 / d if d > 0.0 else 1.0
        for p in range(k + 1, m):
            for b in range(BLOCK):
                chol[p, k, b] = gram[p, k, b]
            for t in range(k):
                for b in range(BLOCK):
                    chol[p, k, b] -= chol[p, t, b] * chol[k, t, b]
            for b in range(BLOCK):
                chol[p, k, b] *= inv_diag[k, b]
    # tr(G^{-1}) = ||L^{-1}||_F^2; column k of L^{-1} by forward substitution of e_k
    for b in range(BLOCK):
        trace_inv[b] = 0.0
    for k in range(m):
        for b in range(BLOCK):
            x[k, b] = inv_diag[k, b]
        for p in range(k + 1, m):
            for b in range(BLOCK):
                x[p, b] = -chol[p, k, b] * x[k, b]
            for t in range(k + 1, p):
                for b in range(BLOCK):
                    x[p, b] -= chol[p, t, b] * x[t, b]
            for b in range(BLOCK):
                x[p, b] *= inv_diag[p, b]
        for p in range(k, m):
            for b in range(BLOCK):
                trace_inv[b] += x[p, b] * x[p, b]
    for b in range(BLOCK):
        w[b] = chol[0, 0, b]
    for k in range(1, m):
        for b in range(BLOCK):
            w[b] *= chol[k, k, b]
    for b in range(BLOCK):
        trace = gram[0, 0, b]
        for k in range(1, m):
            trace += gram[k, k, b]
        # a failed pivot made w 0; NaN counts as singular
        singular[b] = w[b] == 0.0 or not trace * trace_inv[b] * SINGULAR_TOL <= 1.0
    for b in range(BLOCK):
        w[b] = 0.0 if singular[b] else w[b]


@njit(cache=True, fastmath=_FASTMATH)
def _solve_column(jac, rows, i, chol, inv_diag, y):
    """y (m, BLOCK) = L^{-1} J_r[:, i] by forward substitution."""
    m = rows.shape[0]
    for p in range(m):
        rp = rows[p]
        for b in range(BLOCK):
            y[p, b] = jac[rp, i, b]
        for t in range(p):
            for b in range(BLOCK):
                y[p, b] -= chol[p, t, b] * y[t, b]
        for b in range(BLOCK):
            y[p, b] *= inv_diag[p, b]


@njit(cache=True, fastmath=_FASTMATH)
def _det_identity_minus_gram(y, mk, det):
    """det (BLOCK,) = det(I_k - Y^T Y) for y (k, m, BLOCK), by Cholesky in mk (k, k, BLOCK).

    The matrix is positive semi-definite in exact arithmetic; a non-positive pivot means det 0.
    """
    k, m = y.shape[0], y.shape[1]
    for a in range(k):
        for c in range(a + 1):
            diag = 1.0 if a == c else 0.0
            for b in range(BLOCK):
                mk[a, c, b] = diag
            for p in range(m):
                for b in range(BLOCK):
                    mk[a, c, b] -= y[a, p, b] * y[c, p, b]
    for b in range(BLOCK):
        det[b] = 1.0
    for a in range(k):
        for c in range(a):
            for b in range(BLOCK):
                mk[a, a, b] -= mk[a, c, b] * mk[a, c, b]
        for b in range(BLOCK):
            piv = mk[a, a, b]
            positive = piv > 0.0
            det[b] = det[b] * piv if positive else 0.0
            mk[a, a, b] = np.sqrt(piv) if positive else 1.0
        for p in range(a + 1, k):
            for c in range(a):
                for b in range(BLOCK):
                    mk[p, a, b] -= mk[p, c, b] * mk[a, c, b]
            for b in range(BLOCK):
                mk[p, a, b] /= mk[a, a, b]


MODE_POSITIONS, MODE_JACOBIANS, MODE_MANIPULABILITY, MODE_SINGLE, MODE_LOCKED = 0, 1, 2, 3, 4


@njit(cache=True, parallel=True, fastmath=_FASTMATH)
def _run(
    mode, theta, kinds, rot, trans, ee_t, rows, passive, out_pos, out_jac, out_w, out_ratio, nchunks
):
    """Drive the block kernels over theta (N, n) in ``nchunks`` parallel chunks of blocks."""
    N, n = theta.shape
    m = rows.shape[0]
    k = passive.shape[0]
    structural_zero = mode == MODE_SINGLE and n - 1 < m or mode == MODE_LOCKED and n - k < m
    nblocks = (N + BLOCK - 1) // BLOCK
    for chunk in prange(nchunks):
        th = np.empty((n, BLOCK))
        sn = np.empty((n, BLOCK))
        cs = np.empty((n, BLOCK))
        st = np.empty((12, BLOCK))
        ee = np.empty((3, BLOCK))
        jac = np.empty((6, n, BLOCK))
        gram = np.empty((m, m, BLOCK))
        chol = np.empty((m, m, BLOCK))
        inv_diag = np.empty((m, BLOCK))
        x = np.empty((m, BLOCK))
        trace_inv = np.empty(BLOCK)
        w = np.empty(BLOCK)
        singular = np.empty(BLOCK, dtype=np.bool_)
        y = np.empty((max(k, 1), m, BLOCK))
        mk = np.empty((k, k, BLOCK))
        acc = np.empty(BLOCK)
        det = np.empty(BLOCK)
        for blk in range(chunk * nblocks // nchunks, (chunk + 1) * nblocks // nchunks):
            s0 = blk * BLOCK
            cnt = min(BLOCK, N - s0)
            _gather(theta, s0, cnt, th)
            _trig(th, kinds, sn, cs)
            _fk(th, sn, cs, kinds, rot, trans, ee_t, st, ee, jac, mode != MODE_POSITIONS)
            if mode == MODE_POSITIONS:
                for b in range(cnt):
                    for i in range(3):
                        out_pos[s0 + b, i] = ee[i, b]
                continue
            if mode == MODE_JACOBIANS:
                for b in range(cnt):
                    for p in range(m):
                        for j in range(n):
                            out_jac[s0 + b, p, j] = jac[rows[p], j, b]
                continue
            _cholesky(jac, rows, gram, chol, inv_diag, x, trace_inv, w, singular)
            for b in range(cnt):
                out_w[s0 + b] = w[b]
            if mode == MODE_SINGLE:
                for i in range(n):
                    if structural_zero:
                        for b in range(BLOCK):
                            acc[b] = 0.0
                    else:
                        _solve_column(jac, rows, i, chol, inv_diag, y[0])
                        for b in range(BLOCK):
                            acc[b] = 1.0
                        for p in range(m):
                            for b in range(BLOCK):
                                acc[b] -= y[0, p, b] * y[0, p, b]
                        for b in range(BLOCK):
                            acc[b] = np.sqrt(max(acc[b], 0.0))
                    for b in range(cnt):
                        out_ratio[s0 + b, i] = np.nan if singular[b] else acc[b]
            elif mode == MODE_LOCKED:
                if structural_zero:
                    for b in range(BLOCK):
                        det[b] = 0.0
                else:
                    for a in range(k):
                        _solve_column(jac, rows, passive[a], chol, inv_diag, y[a])
                    _det_identity_minus_gram(y[:k], mk, det)
                for b in range(cnt):
                    out_ratio[s0 + b, 0] = np.nan if singular[b] else np.sqrt(det[b])


# --------------------------------------------------------------------------------------------
# Public functions.

_EMPTY2 = np.empty((0, 0))
_EMPTY3 = np.empty((0, 0, 0))
_EMPTY1 = np.empty(0)
_NO_PASSIVE = np.empty(0, dtype=np.int64)


def _check_theta(chain: Chain, theta: NDArray) -> NDArray[np.float64]:
    arr = np.asarray(theta)
    if arr.ndim != 2 or arr.shape[1] != chain.n:
        raise ValueError(
            f"theta must have shape (N, {chain.n}) for a {chain.n}-joint chain; "
            f"got shape {arr.shape}"
        )
    try:
        arr = np.ascontiguousarray(arr, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"theta of shape {arr.shape} is not numeric (dtype {arr.dtype})") from None
    if not np.isfinite(arr).all():
        raise ValueError(f"theta of shape {arr.shape} contains non-finite values")
    return arr


def _check_rows(rows: Sequence[int]) -> NDArray[np.int64]:
    r = np.array(list(rows), dtype=np.int64).reshape(-1)
    if r.size == 0 or len(set(r.tolist())) != r.size or r.min() < 0 or r.max() > 5:
        raise ValueError(f"rows must be distinct Jacobian rows in 0..5; got {list(rows)}")
    return r


def _check_passive(chain: Chain, passive: Sequence[int]) -> NDArray[np.int64]:
    p = np.array(list(passive), dtype=np.int64).reshape(-1)
    if len(set(p.tolist())) != p.size or (p.size and (p.min() < 0 or p.max() >= chain.n)):
        raise ValueError(
            f"passive must be distinct column indices in 0..{chain.n - 1}; got {list(passive)}"
        )
    return p


def _launch(
    mode: int,
    chain: Chain,
    theta: NDArray,
    rows: NDArray,
    passive: NDArray,
    out_pos: NDArray,
    out_jac: NDArray,
    out_w: NDArray,
    out_ratio: NDArray,
    workers: int | None,
) -> None:
    if theta.shape[0] == 0:
        return
    available = numba.config.NUMBA_NUM_THREADS
    if workers is None:
        workers = available
    elif int(workers) < 1:
        raise ValueError(f"workers must be a positive integer or None; got {workers}")
    workers = min(int(workers), available)
    nblocks = -(-theta.shape[0] // BLOCK)
    nchunks = min(nblocks, 4 * workers)
    kinds, rot, trans, ee_t = _kernel_constants(chain)
    previous = numba.get_num_threads()
    numba.set_num_threads(workers)
    try:
        _run(
            mode,
            theta,
            kinds,
            rot,
            trans,
            ee_t,
            rows,
            passive,
            out_pos,
            out_jac,
            out_w,
            out_ratio,
            nchunks,
        )
    finally:
        numba.set_num_threads(previous)


def iter_blocks(theta: NDArray, size: int = 1 << 16) -> Iterator[tuple[int, NDArray]]:
    """Yield ``(start, theta[start:start + size])`` views: stream a large batch in bounded memory.

    Results do not depend on how a batch is split, so per-block outputs concatenate to exactly
    the whole-batch outputs.
    """
    if size < 1:
        raise ValueError(f"block size must be positive; got {size}")
    for start in range(0, len(theta), size):
        yield start, theta[start : start + size]


def positions(chain: Chain, theta: NDArray, *, workers: int | None = None) -> NDArray[np.float64]:
    """End-effector origin positions in the world (root) frame.

    Args:
        chain: the serial chain.
        theta: ``(N, n)`` joint coordinates: angle (rad) for revolute/continuous joints,
            displacement (m) for prismatic ones.
        workers: threads to use; ``None`` uses all cores. Results do not depend on it.

    Returns:
        ``(N, 3)`` positions.
    """
    th = _check_theta(chain, theta)
    out = np.empty((th.shape[0], 3))
    _launch(
        MODE_POSITIONS,
        chain,
        th,
        np.arange(6),
        _NO_PASSIVE,
        out,
        _EMPTY3,
        _EMPTY1,
        _EMPTY2,
        workers,
    )
    return out


def jacobians(
    chain: Chain, theta: NDArray, rows: Sequence[int] = range(6), *, workers: int | None = None
) -> NDArray[np.float64]:
    """End-effector frame Jacobians, Pinocchio's ``LOCAL_WORLD_ALIGNED`` convention.

    Rows 0-2 are the linear velocity of the ee origin in world axes, rows 3-5 the angular
    velocity in world axes; ``rows`` selects (and orders) the rows returned.

    Returns:
        ``(N, len(rows), n)`` Jacobians.
    """
    th = _check_theta(chain, theta)
    r = _check_rows(rows)
    out = np.empty((th.shape[0], r.size, chain.n))
    _launch(MODE_JACOBIANS, chain, th, r, _NO_PASSIVE, _EMPTY2, out, _EMPTY1, _EMPTY2, workers)
    return out


def manipulability(
    chain: Chain, theta: NDArray, rows: Sequence[int] = range(6), *, workers: int | None = None
) -> NDArray[np.float64]:
    r"""Yoshikawa manipulability on the given Jacobian rows, Eq. (8).

    .. math:: w = \sqrt{\det(J J^T)}

    computed as the product of the Cholesky diagonal of :math:`J J^T`; 0 where the arm is
    singular, :math:`\\mathrm{cond}(J) \\gtrsim 10^5` (see :data:`SINGULAR_TOL`).

    Returns:
        ``(N,)`` manipulability.
    """
    th = _check_theta(chain, theta)
    r = _check_rows(rows)
    w = np.empty(th.shape[0])
    _launch(MODE_MANIPULABILITY, chain, th, r, _NO_PASSIVE, _EMPTY2, _EMPTY3, w, _EMPTY2, workers)
    return w


def single_failure_ratios(
    chain: Chain, theta: NDArray, rows: Sequence[int] = range(6), *, workers: int | None = None
) -> tuple[NDArray, NDArray]:
    r"""Manipulability and its ratio for every single deleted (locked) column, Eq. (10).

    From one Cholesky factor :math:`G = J J^T = L L^T` per configuration, the matrix determinant
    lemma gives every single-column deletion:

    .. math:: \frac{w_{-i}}{w} = \sqrt{\max\left(0,\ 1 - \lVert L^{-1} j_i \rVert^2\right)}

    Returns:
        ``(w, ratio)``: ``w`` ``(N,)``; ``ratio`` ``(N, n)`` with ``ratio[:, i] = w_{-i} / w``.
        ``ratio`` is NaN where the full arm is singular, exactly 0 where deleting one column
        leaves fewer columns than rows; never inf.
    """
    th = _check_theta(chain, theta)
    r = _check_rows(rows)
    w = np.empty(th.shape[0])
    ratio = np.empty((th.shape[0], chain.n))
    _launch(MODE_SINGLE, chain, th, r, _NO_PASSIVE, _EMPTY2, _EMPTY3, w, ratio, workers)
    return w, ratio


def locked_ratio(
    chain: Chain,
    theta: NDArray,
    passive: Sequence[int],
    rows: Sequence[int] = range(6),
    *,
    workers: int | None = None,
) -> tuple[NDArray, NDArray]:
    r"""Manipulability and its ratio with the ``passive`` columns deleted, Eq. (10)-(12).

    .. math:: \frac{w_p^2}{w^2} = \frac{\det(G - C C^T)}{\det G} = \det(I_k - Y^T Y),
        \quad Y = L^{-1} C

    with ``C`` the passive columns of the Jacobian and ``G = L L^T``.

    Returns:
        ``(w, ratio)``, both ``(N,)``; ``ratio`` is NaN where the full arm is singular, 1 for an
        empty passive set, exactly 0 where fewer active columns than rows remain.
    """
    th = _check_theta(chain, theta)
    r = _check_rows(rows)
    p = _check_passive(chain, passive)
    w = np.empty(th.shape[0])
    ratio = np.empty((th.shape[0], 1))
    _launch(MODE_LOCKED, chain, th, r, p, _EMPTY2, _EMPTY3, w, ratio, workers)
    return w, ratio[:, 0]
