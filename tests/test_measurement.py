import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

from dct_drake.camera import CameraNoise, SimulatedCamera
from dct_drake.measurement import GateReason, MeasurementGate, MeasurementGateParams

P_TK = np.array([[-0.03, -0.03, 0.0], [0.03, -0.03, 0.0], [0.03, 0.03, 0.0],
                 [-0.03, 0.03, 0.0], [0.0, 0.0, 0.02]])
X_CT0 = RigidTransform(RollPitchYaw(0.1, 0.0, 0.2), [0.0, 0.0, 0.4])


def measurement(X_CT=X_CT0, X_WC=None):
    """Keyword arguments of MeasurementGate.update for the target at X_CT."""
    return dict(p_CK=X_CT.multiply(P_TK.T).T, X_CT=X_CT, X_WC=X_WC)


def primed_gate(**params):
    gate = MeasurementGate(MeasurementGateParams(**params))
    assert gate.update(1.03, t_measured=1.0, **measurement()).accepted
    return gate


def assert_rejected_and_held(gate, decision, reason):
    held = gate.last
    assert not decision.accepted and decision.reason == reason
    assert gate.last is held and gate.last.t_measured == 1.0


def test_accepts_a_good_measurement_and_holds_a_copy():
    gate = MeasurementGate()
    assert gate.last is None
    kwargs = measurement()
    decision = gate.update(0.53, t_measured=0.5, **kwargs)
    assert decision.accepted and decision.reason is GateReason.ACCEPTED
    kwargs["p_CK"][0] = 99.0  # the caller reusing its buffer does not change the held value
    np.testing.assert_allclose(gate.last.p_CK, X_CT0.multiply(P_TK.T).T)
    assert gate.counts[GateReason.ACCEPTED] == 1


@pytest.mark.parametrize("fault, reason", [
    ("nan_keypoint", GateReason.NON_FINITE),
    ("inf_pose", GateReason.NON_FINITE),
    ("two_keypoints", GateReason.TOO_FEW_KEYPOINTS),
    ("collinear", GateReason.DEGENERATE_KEYPOINTS),
    ("coincident", GateReason.DEGENERATE_KEYPOINTS),
    ("dropped", GateReason.DROPPED),
])
def test_faulty_measurement_rejected_and_held_value_kept(fault, reason):
    gate = primed_gate()
    kwargs = measurement()
    p = kwargs["p_CK"]
    if fault == "nan_keypoint":
        p[1, 2] = np.nan  # a partial NaN row is a fault, not an unmeasured point
    elif fault == "inf_pose":
        kwargs["X_CT"] = RigidTransform(RotationMatrix(), [0.0, np.inf, 0.4])
    elif fault == "two_keypoints":
        p[2:] = np.nan
    elif fault == "collinear":
        kwargs["p_CK"] = np.column_stack([np.linspace(-0.05, 0.05, 5), np.zeros(5),
                                          np.full(5, 0.4)])
    elif fault == "coincident":
        p[:] = p[0]
    elif fault == "dropped":
        kwargs["dropped"] = True
    decision = gate.update(1.0 + 1 / 30 + 0.03, t_measured=1.0 + 1 / 30, **kwargs)
    assert_rejected_and_held(gate, decision, reason)
    assert gate.counts[reason] == 1


def test_unmeasured_rows_are_not_faults():
    gate = MeasurementGate()
    kwargs = measurement()
    kwargs["p_CK"][0] = np.nan
    assert gate.update(0.1, t_measured=0.08, **kwargs).accepted
    mask = np.array([False, True, True, False, True])
    kwargs["p_CK"][3] = np.inf  # masked out
    assert gate.update(0.2, t_measured=0.18, keypoint_valid=mask, p_CK=kwargs["p_CK"]).accepted
    np.testing.assert_array_equal(gate.last.keypoint_valid, mask)


def test_stale_and_future_measurements_rejected():
    gate = primed_gate()
    assert_rejected_and_held(gate, gate.update(1.05, t_measured=1.0, **measurement()),
                             GateReason.STALE_NOT_NEWER)
    assert_rejected_and_held(gate, gate.update(1.05, t_measured=0.99, **measurement()),
                             GateReason.STALE_NOT_NEWER)
    # Newer than the held one but 0.12 s old when checked (limit 0.1 s).
    assert_rejected_and_held(gate, gate.update(1.14, t_measured=1.02, **measurement()),
                             GateReason.STALE_TOO_OLD)
    assert_rejected_and_held(gate, gate.update(1.05, t_measured=1.06, **measurement()),
                             GateReason.FROM_FUTURE)
    assert gate.update(1.11, t_measured=1.02, **measurement()).accepted


def test_pose_jump_rejected_within_speed_bound_accepted():
    # Bound after 1/30 s: 2 x 0.5 m/s x 0.0333 s + 0.01 m = 0.043 m; 2 x 2 rad/s x 0.0333 s
    # + 0.05 rad = 0.183 rad.
    dt = 1 / 30
    gate = primed_gate()
    jumped = RigidTransform([0.05, 0.0, 0.0]) @ X_CT0
    assert_rejected_and_held(gate, gate.update(1.0 + dt + 0.03, t_measured=1.0 + dt,
                                               **measurement(jumped)), GateReason.POSE_JUMP)
    turned = X_CT0 @ RigidTransform(RotationMatrix.MakeZRotation(0.2), np.zeros(3))
    assert_rejected_and_held(gate, gate.update(1.0 + dt + 0.03, t_measured=1.0 + dt,
                                               **measurement(turned)), GateReason.POSE_JUMP)
    moved = RigidTransform([0.035, 0.0, 0.0]) @ X_CT0 @ RigidTransform(
        RotationMatrix.MakeZRotation(0.15), np.zeros(3))
    assert gate.update(1.0 + dt + 0.03, t_measured=1.0 + dt, **measurement(moved)).accepted
    # After a 0.3 s gap the target may have gone farther: 2 x 0.5 x 0.3 + 0.01 = 0.31 m.
    far = RigidTransform([0.25, 0.0, 0.0]) @ moved
    assert gate.update(1.0 + dt + 0.33, t_measured=1.0 + dt + 0.3, **measurement(far)).accepted


def test_pose_jump_without_pose_uses_keypoint_centroid():
    gate = MeasurementGate()
    p = X_CT0.multiply(P_TK.T).T
    assert gate.update(1.03, t_measured=1.0, p_CK=p).accepted
    decision = gate.update(1.07, t_measured=1.04, p_CK=p + [0.0, 0.1, 0.0])
    assert decision.reason is GateReason.POSE_JUMP


def test_pose_jump_judged_in_world_when_camera_pose_known():
    dt = 1 / 30
    X_WC = RigidTransform(RollPitchYaw(np.pi, 0, 0), [0.5, 0.0, 0.6])
    gate = MeasurementGate()
    assert gate.update(1.03, t_measured=1.0, **measurement(X_CT0, X_WC)).accepted
    # The camera moved 0.1 m with the target still: large change of X_CT, no world jump.
    X_WC_moved = RigidTransform([0.1, 0.0, 0.0]) @ X_WC
    X_CT_seen = X_WC_moved.inverse() @ X_WC @ X_CT0
    assert gate.update(1.0 + dt + 0.03, t_measured=1.0 + dt,
                       **measurement(X_CT_seen, X_WC_moved)).accepted
    # The camera moved 0.1 m and X_CT stayed the same: the target jumped 0.1 m in world.
    X_WC_more = RigidTransform([0.1, 0.0, 0.0]) @ X_WC_moved
    decision = gate.update(1.0 + 2 * dt + 0.03, t_measured=1.0 + 2 * dt,
                           **measurement(X_CT_seen, X_WC_more))
    assert decision.reason is GateReason.POSE_JUMP


def test_require_pose():
    gate = MeasurementGate(MeasurementGateParams(require_pose=True))
    kwargs = measurement()
    kwargs["X_CT"] = None
    assert gate.update(0.1, t_measured=0.08, **kwargs).reason is GateReason.NO_POSE


def test_lost_timeout_ramp_and_recovery():
    gate = MeasurementGate(MeasurementGateParams(lost_timeout_s=0.5, ramp_s=0.2))
    assert gate.lost(0.0) and gate.velocity_scale(0.0) == 0.0
    gate.update(1.03, t_measured=1.0, **measurement())
    for t, lost, scale in [(1.03, False, 1.0), (1.4, False, 1.0), (1.5, False, 1.0),
                           (1.55, True, 0.75), (1.6, True, 0.5), (1.7, True, 0.0),
                           (3.0, True, 0.0)]:
        assert gate.lost(t) is lost, t
        assert gate.velocity_scale(t) == pytest.approx(scale, abs=1e-9), t
    # Faulty measurements during the loss do not restore the command.
    bad = measurement()
    bad["p_CK"][:] = 0.0
    gate.update(3.03, t_measured=3.0, **bad)
    assert gate.lost(3.03) and gate.velocity_scale(3.03) == 0.0
    # The target is seen again: full speed at once (the jump bound has grown with the gap).
    far = RigidTransform([0.3, 0.0, 0.0]) @ X_CT0
    assert gate.update(3.1, t_measured=3.07, **measurement(far)).accepted
    assert not gate.lost(3.1) and gate.velocity_scale(3.1) == 1.0


def test_camera_frames_through_the_gate():
    camera = SimulatedCamera(noise=CameraNoise(dropout_rate=0.3), seed=5)
    gate = MeasurementGate()
    X_WT = RigidTransform([0.5, 0.0, 0.0])
    X_WC = RigidTransform(RollPitchYaw(np.pi, 0, 0), [0.5, 0.0, 0.4])
    reasons = []
    for k in range(30):
        t = k / 30
        camera.capture(t, X_WC, X_WT.multiply(P_TK.T).T, p_TK=P_TK)
        frame = camera.latest_delivered(t)
        if frame is not None and (gate.last is None or frame.t_capture > gate.last.t_measured):
            reasons.append(gate.update_frame(t, frame).reason)
    assert set(reasons) == {GateReason.ACCEPTED, GateReason.DROPPED}
    assert 3 <= reasons.count(GateReason.DROPPED) <= 16
    np.testing.assert_allclose((gate.last.X_WC @ gate.last.X_CT).translation(),
                               X_WT.translation(), atol=0.005)


def test_bad_params_name_the_field():
    with pytest.raises(ValueError, match=r"MeasurementGateParams\.min_keypoints"):
        MeasurementGateParams(min_keypoints=2)
    with pytest.raises(ValueError, match=r"MeasurementGateParams\.lost_timeout_s"):
        MeasurementGateParams(lost_timeout_s=-1.0)
