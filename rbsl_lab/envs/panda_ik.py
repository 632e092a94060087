"""Damped least-squares inverse kinematics for the Panda: a grip-point target to 7 joint targets.

One function, :func:`ik_step`, used by the PandaPushObstacle task on every step (as panda-gym
turns its end-effector displacement into joint targets with PyBullet's IK) and by the deployment
example (``examples/panda_joint_control.py``), which sends the same joint targets to the robot's
joint position controller. The solve is a few Gauss-Newton iterations of

    dq = J^T (J J^T + lambda^2 I)^-1 e + (I - J^+ J) k (q_rest - q)

with ``J`` ``(6, 7)`` the grip site's position and rotation Jacobian, ``e`` ``(6,)`` its position
and orientation error, and a null-space pull towards a rest pose that keeps the elbow up (the arm
has one redundant degree of freedom). No QP solver is needed for one 6-D task on a 7-joint arm,
so the task depends on nothing beyond MuJoCo and numpy (``mink`` solves the general case).
"""

from __future__ import annotations

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

#: Damping lambda of the least-squares solve (m or rad).
DAMPING = 0.02
#: Gain of the null-space pull towards the rest pose (per iteration).
NULL_GAIN = 0.1


def ik_step(
    model: mujoco.MjModel,
    scratch: mujoco.MjData,
    q: ArrayLike,
    site: int,
    target_pos: ArrayLike,
    target_quat: ArrayLike,
    qpos_index: NDArray[np.int64],
    dof_index: NDArray[np.int64],
    q_rest: ArrayLike,
    iterations: int = 3,
) -> NDArray[np.float64]:
    """Joint targets ``(7,)`` that put ``site`` at ``target_pos`` with orientation ``target_quat``.

    Args:
        model: The compiled model.
        scratch: An ``MjData`` of that model used for kinematics only (its ``qpos`` is
            overwritten; never the simulation's own data).
        q: Current arm joint positions ``(7,)``.
        site: Id of the controlled site (the grip point).
        target_pos: Target site position ``(3,)`` in the world frame.
        target_quat: Target site orientation ``(4,)`` (w, x, y, z).
        qpos_index: Addresses of the 7 arm joints in ``qpos`` ``(7,)``.
        dof_index: Addresses of the 7 arm joints in ``qvel`` ``(7,)``.
        q_rest: Rest pose ``(7,)`` the redundant degree of freedom is pulled towards.
        iterations: Gauss-Newton iterations.

    Returns:
        Joint positions ``(7,)`` within the joints' ranges.
    """
    qv = np.array(q, dtype=np.float64, copy=True)
    target = np.asarray(target_pos, dtype=np.float64)
    tq = np.asarray(target_quat, dtype=np.float64)
    rest = np.asarray(q_rest, dtype=np.float64)
    lo = model.jnt_range[model.dof_jntid[dof_index], 0]
    hi = model.jnt_range[model.dof_jntid[dof_index], 1]
    jacp = np.zeros((3, model.nv))
    jacr = np.zeros((3, model.nv))
    cur = np.zeros(4)
    err_rot = np.zeros(3)
    for _ in range(iterations):
        scratch.qpos[qpos_index] = qv
        mujoco.mj_kinematics(model, scratch)
        mujoco.mj_comPos(model, scratch)
        mujoco.mj_jacSite(model, scratch, jacp, jacr, site)
        mujoco.mju_mat2Quat(cur, scratch.site_xmat[site])
        mujoco.mju_subQuat(err_rot, tq, cur)
        # mju_subQuat gives the error in the current frame; the Jacobian is in the world frame.
        err_world = scratch.site_xmat[site].reshape(3, 3) @ err_rot
        e = np.concatenate([target - scratch.site_xpos[site], err_world])
        jac = np.vstack([jacp[:, dof_index], jacr[:, dof_index]])
        jjt = jac @ jac.T + DAMPING**2 * np.eye(6)
        dq = jac.T @ np.linalg.solve(jjt, e)
        pinv = jac.T @ np.linalg.inv(jjt)
        dq += (np.eye(7) - pinv @ jac) @ (NULL_GAIN * (rest - qv))
        qv = np.clip(qv + dq, lo, hi)
    return qv
