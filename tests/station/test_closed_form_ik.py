"""The closed-form differential IK is Drake's QP step where no limit binds, and the QP where one
would."""

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.inverse_kinematics import (
    DifferentialInverseKinematicsStatus,
    DoDifferentialInverseKinematics,
)

from coupled_dmp.station.loop.task import plan_task
from coupled_dmp.station.scenario import load_scenario
from coupled_dmp.station.world.kinematics import ClosedFormDiffIK, differential_ik_parameters

DT = 0.005


@pytest.fixture(scope="module")
def plan():
    return plan_task(load_scenario("contact-short"))["left"]


def _qp_step(plan, q, X_desired):
    """Drake's step: its QP from q with the integrator's parameters."""
    plant = plan.controller_plant
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, q)
    parameters = differential_ik_parameters(plant, plan.q0)
    parameters.set_time_step(DT)
    result = DoDifferentialInverseKinematics(plant, context, X_desired, plan.tool_frame,
                                             parameters)
    return q + DT * result.joint_velocities, result.status


def _pose(plan, q):
    plant = plan.controller_plant
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, q)
    return plant.CalcRelativeTransform(context, plant.world_frame(), plan.tool_frame)


def test_where_no_limit_binds_it_is_the_qps_step_without_the_qp(plan):
    ik = ClosedFormDiffIK(plan.controller_plant, plan.tool_frame, DT, plan.q0)
    rng = np.random.default_rng(7)
    for _ in range(50):
        # Postures around the nominal one, the goal a step of a DMP away (1 mm, 0.1 deg).
        q = plan.q0 + rng.normal(0.0, 0.1, 7)
        X = _pose(plan, q)
        X_desired = RigidTransform(
            RotationMatrix(RollPitchYaw(rng.normal(0.0, 0.002, 3))) @ X.rotation(),
            X.translation() + rng.normal(0.0, 0.001, 3))
        q_next, status = ik.step(q, X_desired)
        q_qp, qp_status = _qp_step(plan, q, X_desired)
        assert status == qp_status == DifferentialInverseKinematicsStatus.kSolutionFound
        # OSQP polishes this QP's solution: the same step to round-off.
        np.testing.assert_allclose(q_next, q_qp, rtol=0, atol=1e-12)
    # Most of the 50 were the closed form's (a few postures start near a limit: the QP's).
    assert ik.qp_steps <= 10


def test_a_step_a_limit_would_bind_is_the_qps(plan):
    ik = ClosedFormDiffIK(plan.controller_plant, plan.tool_frame, DT, plan.q0)
    plant = plan.controller_plant
    upper = plant.GetPositionUpperLimits()
    # Joint 4 a hair below its upper limit, the goal 2 cm away: the closed form's step would
    # cross the limit (or a velocity limit); the QP's keeps it.
    q = plan.q0.copy()
    q[3] = upper[3] - 1e-4
    X = _pose(plan, q)
    X_desired = RigidTransform(X.rotation(), X.translation() + np.array([0.0, 0.0, 0.02]))
    q_next, status = ik.step(q, X_desired)
    q_qp, qp_status = _qp_step(plan, q, X_desired)
    assert ik.qp_steps == 1
    assert status == qp_status
    np.testing.assert_allclose(q_next, q_qp, rtol=0, atol=1e-12)
    assert np.all(q_next <= upper + 1e-9)
    velocity_limit = plant.GetVelocityUpperLimits()
    assert np.all(np.abs(q_next - q) / DT <= velocity_limit + 1e-6)


def test_bad_arguments_are_refused(plan):
    with pytest.raises(ValueError, match=r"time_step must be > 0, got 0.0"):
        ClosedFormDiffIK(plan.controller_plant, plan.tool_frame, 0.0, plan.q0)
    with pytest.raises(ValueError, match=r"velocity_limit_scale must lie in \(0, 1\], got 1.5"):
        ClosedFormDiffIK(plan.controller_plant, plan.tool_frame, DT, plan.q0,
                         velocity_limit_scale=1.5)
