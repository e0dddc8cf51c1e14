"""Universal Robots kinematics: published DH parameters, forward and analytic inverse kinematics.

Frames: ``base`` is the controller's base frame (the frame of URScript poses, z up), and the
kinematics end at the tool flange (``flange``); the TCP offset of ``set_tcp`` is applied on top
(:func:`thermoteach_app.core.robot.interpolate.tcp_matrix`). The standard DH convention is used,
``A_i = Rz(q_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``, with the parameters from Universal Robots'
article "DH parameters for calculations of kinematics and dynamics"; with them the flange pose
of FK equals the controller's reported TCP pose when the TCP offset is zero.

The inverse kinematics is the closed form of Hawkins (2013), vectorized over poses: each pose
has up to 8 solutions, indexed ``branch = 4 * shoulder + 2 * wrist + elbow`` (each bit picks one
sign of an ``arccos``). A path keeps one branch, so that its joints move continuously.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from thermoteach_app.core.robot.errors import RobotModelError

F64 = NDArray[np.float64]
_TWO_PI = 2.0 * np.pi
_DEG = np.pi / 180.0


@dataclass(frozen=True)
class URModel:
    """Kinematic description of one UR arm.

    Attributes
    ----------
    name:
        Lower-case model name (``"ur5e"``).
    d, a, alpha:
        DH parameters in metres and radians (6 each).
    joint_min_rad, joint_max_rad:
        Joint position limits (the controller's +-360 degrees; UR3/UR3e wrist 3 is unlimited).
    max_joint_speed_rad_s:
        Datasheet joint speed limits (the teaching limits in ``RobotLimits`` are lower).
    reach_m:
        Datasheet reach from the base axis.
    servo_period_s:
        Controller cycle time: 2 ms on e-Series, 8 ms on CB3 (``servoj`` streaming period).
    """

    name: str
    d: tuple[float, ...]
    a: tuple[float, ...]
    alpha: tuple[float, ...]
    joint_min_rad: tuple[float, ...]
    joint_max_rad: tuple[float, ...]
    max_joint_speed_rad_s: tuple[float, ...]
    reach_m: float
    servo_period_s: float


_ALPHA = (np.pi / 2, 0.0, 0.0, np.pi / 2, -np.pi / 2, 0.0)
_LIM = (_TWO_PI,) * 6
_LIM_UR3 = (_TWO_PI,) * 5 + (np.inf,)


def _model(name, d1, a2, a3, d4, d5, d6, lim, speeds_deg, reach, period) -> URModel:
    return URModel(
        name=name,
        d=(d1, 0.0, 0.0, d4, d5, d6),
        a=(0.0, a2, a3, 0.0, 0.0, 0.0),
        alpha=_ALPHA,
        joint_min_rad=tuple(-x for x in lim),
        joint_max_rad=lim,
        max_joint_speed_rad_s=tuple(s * _DEG for s in speeds_deg),
        reach_m=reach,
        servo_period_s=period,
    )


#: The supported arms, by lower-case name.
UR_MODELS: dict[str, URModel] = {
    m.name: m
    for m in (
        _model("ur3e", 0.15185, -0.24355, -0.2132, 0.13105, 0.08535, 0.0921, _LIM_UR3,
               (180, 180, 180, 360, 360, 360), 0.50, 0.002),
        _model("ur5e", 0.1625, -0.425, -0.3922, 0.1333, 0.0997, 0.0996, _LIM,
               (180,) * 6, 0.85, 0.002),
        _model("ur10e", 0.1807, -0.6127, -0.57155, 0.17415, 0.11985, 0.11655, _LIM,
               (120, 120, 180, 180, 180, 180), 1.30, 0.002),
        _model("ur16e", 0.1807, -0.4784, -0.36, 0.17415, 0.11985, 0.11655, _LIM,
               (120, 120, 180, 180, 180, 180), 0.90, 0.002),
        _model("ur3", 0.1519, -0.24365, -0.21325, 0.11235, 0.08535, 0.0819, _LIM_UR3,
               (180, 180, 180, 360, 360, 360), 0.50, 0.008),
        _model("ur5", 0.089159, -0.425, -0.39225, 0.10915, 0.09465, 0.0823, _LIM,
               (180,) * 6, 0.85, 0.008),
        _model("ur10", 0.1273, -0.612, -0.5723, 0.163941, 0.1157, 0.0922, _LIM,
               (120, 120, 180, 180, 180, 180), 1.30, 0.008),
    )
}  # fmt: skip


def get_model(name: str | URModel) -> URModel:
    """The :class:`URModel` for a name such as ``"ur5e"`` (case-insensitive)."""
    if isinstance(name, URModel):
        return name
    key = str(name).strip().lower()
    if key not in UR_MODELS:
        raise RobotModelError(f"unknown robot model {name!r}; known: {', '.join(UR_MODELS)}")
    return UR_MODELS[key]


def _dh(theta: F64, d: float, a: float, alpha: float) -> F64:
    """(..., 4, 4) DH matrices for joint angles ``theta`` (...)."""
    ct, st = np.cos(theta), np.sin(theta)
    ca, sa = np.cos(alpha), np.sin(alpha)
    m = np.zeros(theta.shape + (4, 4))
    m[..., 0, 0], m[..., 0, 1], m[..., 0, 2], m[..., 0, 3] = ct, -st * ca, st * sa, a * ct
    m[..., 1, 0], m[..., 1, 1], m[..., 1, 2], m[..., 1, 3] = st, ct * ca, -ct * sa, a * st
    m[..., 2, 1], m[..., 2, 2], m[..., 2, 3] = sa, ca, d
    m[..., 3, 3] = 1.0
    return m


def _dh_inv(theta: F64, d: float, a: float, alpha: float) -> F64:
    """(..., 4, 4) inverses of DH matrices, in closed form ``[R^T, -R^T p]``."""
    ct, st = np.cos(theta), np.sin(theta)
    ca, sa = np.cos(alpha), np.sin(alpha)
    m = np.zeros(theta.shape + (4, 4))
    m[..., 0, 0], m[..., 0, 1], m[..., 0, 3] = ct, st, -a
    m[..., 1, 0], m[..., 1, 1], m[..., 1, 2], m[..., 1, 3] = -st * ca, ct * ca, sa, -d * sa
    m[..., 2, 0], m[..., 2, 1], m[..., 2, 2], m[..., 2, 3] = st * sa, -ct * sa, ca, -d * ca
    m[..., 3, 3] = 1.0
    return m


def forward_kinematics_frames(model: URModel, q: ArrayLike) -> F64:
    """Poses of the base and the six link frames: (..., 7, 4, 4), ``T_base_link_i``.

    Parameters
    ----------
    model:
        The arm.
    q:
        (..., 6) joint angles in radians.
    """
    q = np.asarray(q, dtype=np.float64)
    if q.shape[-1:] != (6,):
        raise ValueError(f"joint angles must have shape (..., 6), got {q.shape}")
    frames = np.empty(q.shape[:-1] + (7, 4, 4))
    frames[..., 0, :, :] = np.eye(4)
    for i in range(6):
        frames[..., i + 1, :, :] = frames[..., i, :, :] @ _dh(
            q[..., i], model.d[i], model.a[i], model.alpha[i]
        )
    return frames


def forward_kinematics(model: URModel, q: ArrayLike) -> F64:
    """Flange pose ``T_base_flange`` (..., 4, 4) for joint angles ``q`` (..., 6) in radians."""
    q = np.asarray(q, dtype=np.float64)
    if q.shape[-1:] != (6,):
        raise ValueError(f"joint angles must have shape (..., 6), got {q.shape}")
    t = _dh(q[..., 0], model.d[0], model.a[0], model.alpha[0])
    for i in range(1, 6):
        t = t @ _dh(q[..., i], model.d[i], model.a[i], model.alpha[i])
    return t


def inverse_kinematics(
    model: URModel, T_base_flange: ArrayLike, q6_singular: float = 0.0
) -> tuple[F64, NDArray[np.bool_]]:  # noqa: N803
    """All analytic IK solutions of flange poses.

    Parameters
    ----------
    model:
        The arm.
    T_base_flange:
        (N, 4, 4) or (4, 4) flange poses in the base frame, metres.
    q6_singular:
        Wrist 3 angle (rad) used where wrist 2 is singular (``sin q5 = 0``) and q6 is free.

    Returns
    -------
    q:
        (N, 8, 6) joint angles in (-pi, pi], NaN where a branch has no solution.
    valid:
        (N, 8) True where the branch solves the pose.
    """
    T = np.asarray(T_base_flange, dtype=np.float64)  # noqa: N806
    single = T.ndim == 2
    T = T.reshape(-1, 4, 4)  # noqa: N806
    n = T.shape[0]
    d1, d4, d5, d6 = model.d[0], model.d[3], model.d[4], model.d[5]
    a2, a3 = model.a[1], model.a[2]
    q = np.full((n, 2, 2, 2, 6), np.nan)
    ok = np.ones((n, 2, 2, 2), dtype=bool)

    p06 = T[:, :3, 3]
    p05 = p06 - d6 * T[:, :3, 2]
    r = np.hypot(p05[:, 0], p05[:, 1])
    with np.errstate(divide="ignore", invalid="ignore"):
        cphi = d4 / r
    ok &= (np.abs(cphi) <= 1.0)[:, None, None, None]
    phi = np.arccos(np.clip(cphi, -1.0, 1.0))
    psi = np.arctan2(p05[:, 1], p05[:, 0])
    q1 = np.stack([psi + phi + np.pi / 2, psi - phi + np.pi / 2], axis=1)  # (n, 2)
    s1, c1 = np.sin(q1), np.cos(q1)

    c5 = (p06[:, 0, None] * s1 - p06[:, 1, None] * c1 - d4) / d6  # (n, 2)
    ok &= (np.abs(c5) <= 1.0 + 1e-12)[:, :, None, None]
    acos5 = np.arccos(np.clip(c5, -1.0, 1.0))
    q5 = np.stack([acos5, -acos5], axis=2)  # (n, 2, 2)
    s5 = np.sin(q5)
    num = (-T[:, 0, 1, None] * s1 + T[:, 1, 1, None] * c1)[:, :, None]
    den = (T[:, 0, 0, None] * s1 - T[:, 1, 0, None] * c1)[:, :, None]
    singular = np.abs(s5) < 1e-10
    safe_s5 = np.where(singular, 1.0, s5)
    q6 = np.where(singular, q6_singular, np.arctan2(num / safe_s5, den / safe_s5))  # (n, 2, 2)

    q1b = np.broadcast_to(q1[:, :, None], q5.shape)
    T01_inv = _dh_inv(q1b, d1, 0.0, model.alpha[0])  # noqa: N806
    T45_inv = _dh_inv(q5, d5, 0.0, model.alpha[4])  # noqa: N806
    T56_inv = _dh_inv(q6, d6, 0.0, model.alpha[5])  # noqa: N806
    T14 = T01_inv @ T[:, None, None] @ T56_inv @ T45_inv  # noqa: N806
    x, y = T14[..., 0, 3], T14[..., 1, 3]
    c3 = (x * x + y * y - a2 * a2 - a3 * a3) / (2.0 * a2 * a3)
    ok &= (np.abs(c3) <= 1.0 + 1e-12)[..., None]
    acos3 = np.arccos(np.clip(c3, -1.0, 1.0))
    q3 = np.stack([acos3, -acos3], axis=-1)  # (n, 2, 2, 2)
    s3 = np.sin(q3)
    c3c = np.cos(q3)
    q2 = np.arctan2(y, x)[..., None] - np.arctan2(a3 * s3, a2 + a3 * c3c)
    T12_inv = _dh_inv(q2, 0.0, a2, 0.0)  # noqa: N806
    T23_inv = _dh_inv(q3, 0.0, a3, 0.0)  # noqa: N806
    T34 = T23_inv @ T12_inv @ T14[..., None, :, :]  # noqa: N806
    q4 = np.arctan2(T34[..., 1, 0], T34[..., 0, 0])

    q[..., 0] = q1[:, :, None, None]
    q[..., 1] = q2
    q[..., 2] = q3
    q[..., 3] = q4
    q[..., 4] = q5[..., None]
    q[..., 5] = q6[..., None]
    q = (q + np.pi) % _TWO_PI - np.pi
    q = np.where(ok[..., None], q, np.nan).reshape(n, 8, 6)
    ok = ok.reshape(n, 8)
    if single:
        return q[0], ok[0]
    return q, ok


def wrap_near(q: ArrayLike, reference: ArrayLike) -> F64:
    """Shift each angle of ``q`` by a multiple of 2 pi to lie within pi of ``reference``."""
    q = np.asarray(q, dtype=np.float64)
    ref = np.asarray(reference, dtype=np.float64)
    return q + _TWO_PI * np.round((ref - q) / _TWO_PI)


#: Weights of the joints in the distance of a branch to the seed: the shoulder, upper arm and
#: elbow set the arm's posture; the wrists follow the tool orientation, and wrist 3 only rolls
#: the tool, so a seed's wrist 3 says little about which posture the user meant.
_SEED_WEIGHTS = np.array([1.0, 1.0, 1.0, 0.5, 0.5, 0.25])


def _choose_branch(model: URModel, sols: F64, valid: NDArray[np.bool_], seed: F64) -> int:
    """The IK branch of a path: elbow above the base plane, most waypoints reached, nearest the seed.

    Ranked at the first reachable waypoint by (1) the elbow on the free side of the base
    mounting plane (z > 0: an elbow below it goes through the table the arm stands on), (2)
    the number of path waypoints the branch reaches, (3) the weighted distance of its joints
    (each wrapped to within pi of the seed) to the seed.
    """
    first = int(np.argmax(valid.any(axis=1)))
    ok = valid[first]
    cand = wrap_near(np.where(ok[:, None], sols[first], 0.0), seed)
    dist = np.sqrt(np.sum(_SEED_WEIGHTS * (cand - seed) ** 2, axis=1))
    elbow_z = forward_kinematics_frames(model, cand)[:, 2, 2, 3]
    order = np.lexsort((dist, -valid.sum(axis=0), elbow_z < 0.0, ~ok))
    return int(order[0])


def solve_path_ik(
    model: URModel,
    T_base_flange: ArrayLike,  # noqa: N803
    q_seed: ArrayLike,
    branch: int | None = None,
) -> tuple[F64, NDArray[np.bool_], int]:
    """Joint angles for a path of flange poses along one continuous IK branch.

    Parameters
    ----------
    model:
        The arm.
    T_base_flange:
        (N, 4, 4) flange poses in the base frame.
    q_seed:
        (6,) joint angles (rad) the robot starts near; picks the multiple of 2 pi of each joint
        at the first reachable waypoint, and helps pick the branch (see :func:`_choose_branch`).
    branch:
        Force this IK branch (0..7) instead of choosing one.

    Returns
    -------
    q:
        (N, 6) joint angles, unwrapped along the path (NaN where unreachable on the branch).
    reachable:
        (N,) True where the branch solves the pose.
    branch:
        The branch used (-1 if no waypoint is reachable).
    """
    seed = np.asarray(q_seed, dtype=np.float64).reshape(6)
    sols, valid = inverse_kinematics(model, np.asarray(T_base_flange, dtype=np.float64).reshape(-1, 4, 4))
    n = sols.shape[0]
    any_valid = valid.any(axis=1)
    if branch is None:
        if not any_valid.any():
            return np.full((n, 6), np.nan), np.zeros(n, dtype=bool), -1
        branch = _choose_branch(model, sols, valid, seed)
    q = sols[:, branch, :].copy()
    reachable = valid[:, branch].copy()
    if not reachable.any():
        return q, reachable, branch
    # Forward-fill unreachable rows so that unwrap sees a continuous sequence, then restore NaN.
    idx = np.where(reachable, np.arange(n), 0)
    np.maximum.accumulate(idx, out=idx)
    first_ok = int(np.argmax(reachable))
    idx[:first_ok] = first_ok
    filled = np.unwrap(q[idx], axis=0)
    filled += _TWO_PI * np.round((seed - filled[first_ok]) / _TWO_PI)
    filled[~reachable] = np.nan
    return filled, reachable, branch
