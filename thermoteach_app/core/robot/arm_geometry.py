"""A UR arm drawn from its DH parameters: the centre line of its links for a 3D view (Qt-free).

No meshes: each link is a straight segment between points of the kinematic chain, which a
view draws as a tube. The upper arm and forearm of a UR are offset sideways from the base
axis by about ``d4`` (the shoulder and elbow joints stick out); the points below put both
segments at that offset, so the drawing has a UR's silhouette and its wrist and flange lie
exactly where the kinematics put them.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from thermoteach_app.core.robot.interpolate import tcp_matrix
from thermoteach_app.core.robot.kinematics import URModel, forward_kinematics_frames, get_model

F64 = NDArray[np.float64]

#: Names of the points of :func:`arm_points`, in order.
ARM_POINTS = ("base", "shoulder", "shoulder side", "elbow side", "wrist 1", "wrist 2", "flange", "tcp")


def arm_points(model: URModel | str, q: ArrayLike, tcp: ArrayLike | None = None) -> F64:
    """(8, 3) points of the arm's centre line in the base frame, metres (see :data:`ARM_POINTS`).

    Parameters
    ----------
    model:
        The arm.
    q:
        (6,) joint angles, radians.
    tcp:
        (6,) ``set_tcp`` vector of the tool (m, axis-angle rad); None: the flange.

    The ``flange`` point is the flange of forward kinematics, ``tcp`` the tool centre point.
    """
    m = get_model(model)
    qa = np.asarray(q, dtype=np.float64).reshape(6)
    f = forward_kinematics_frames(m, qa)
    o = f[:, :3, 3]
    z = f[:, :3, 2]
    side = m.d[3]
    t = f[6] @ tcp_matrix(np.zeros(6) if tcp is None else tcp)
    return np.stack(
        [o[0], o[1], o[1] + side * z[1], o[2] + side * z[2], o[4], o[5], o[6], t[:3, 3]]
    )


def link_radius_m(model: URModel | str) -> float:
    """A tube radius that looks like the arm's links: about a quarter of its shoulder offset ``d4``."""
    return 0.33 * get_model(model).d[3]
