"""Scenario variants: named transforms of a loaded scenario, as plain data.

A sweep is scenarios x methods x attempts x variants. A variant is a tuple of steps applied in
order to the scenario as loaded (in the worker, so it crosses processes as plain data); each
step is ``(kind, *arguments)``:

- ``("plant", mode)``: ``robot.plant`` (``dynamic`` or ``kinematic``);
- ``("profile", name)``: ``perception.profile`` (``marker`` or ``learned_keypoints``);
- ``("commander", name)``: ``robot.commander`` (``legacy`` or ``drake``);
- ``("noise", px)``: the keypoint noise of the scenario's profile (px, per image axis):
  ``noise.pixel_sigma_px`` for ``marker``, ``learned_keypoints.sigma_px`` for
  ``learned_keypoints``;
- ``("fault", axis, level)``: a fault of the ``dct-drake faults`` matrix (``apply_fault``);
- ``("set", key, value)``: any field, ``key`` a dotted field path and ``value`` YAML text or a
  number (``--override KEY=VALUE``; ``scenario.override_yaml``), e.g.
  ``("set", "perception.noise.extrinsic_bias_position_m", "0.003")``, or
  ``("set", "estimator", "raw")`` (``--estimator raw``: every method on the raw goal).

The empty variant is the scenario as loaded. A variant names the stored record of its trials
(``variant_label``), so trials of different variants never share a record.
"""

import dataclasses as dc
import re

CARTESIAN_SPEED_LIMIT_M_S = 0.5
"""The Gen3's Cartesian linear speed limit (m/s, ``dct_drake.models``)."""

NOISE_FAULTS = ("dropout_rate", "outlier_rate", "pixel_sigma_px")
"""Fault axes that set a ``perception.noise`` field (``camera.CameraNoise``) to the level."""
PERCEPTION_FAULTS = NOISE_FAULTS + ("latency_s",)
"""Fault axes of the perception: the noise ones and ``perception.latency_s``."""

MOTION_FAULTS = ("target_speed_x_limit", "target_step_m", "leave_view_m")
"""Fault axes that add target motion segments (none at level 0)."""
START_FAULTS = ("near_singular_start", "near_limit_rad")
"""Fault axes that change the start (costly to apply: a plant is built)."""
FAULT_TRANSFORMS = PERCEPTION_FAULTS + MOTION_FAULTS + START_FAULTS
"""Every fault axis ``apply_fault`` knows."""

STEP_ARGUMENTS = {"plant": 1, "profile": 1, "commander": 1, "noise": 1, "fault": 2, "set": 2}
"""The step kinds and how many arguments each takes."""


class VariantError(ValueError):
    """A variant step of an unknown kind, with the wrong arguments, or an unknown fault."""


def as_variant(steps):
    """``steps`` (a sequence of sequences, e.g. a record's JSON lists) as a variant: a tuple
    of tuples; raises VariantError for an unknown kind or a wrong number of arguments."""
    variant = tuple(tuple(step) for step in (steps or ()))
    for step in variant:
        if not step or step[0] not in STEP_ARGUMENTS:
            raise VariantError(f"variant step {step!r}: the kind must be one of "
                               f"{', '.join(STEP_ARGUMENTS)}")
        if len(step) != 1 + STEP_ARGUMENTS[step[0]]:
            raise VariantError(f"variant step {step!r}: {step[0]!r} takes "
                               f"{STEP_ARGUMENTS[step[0]]} argument(s)")
    return variant


def variant_json(variant):
    """The variant as a stored record holds it: a list of lists."""
    return [list(step) for step in as_variant(variant)]


def variant_label(variant):
    """A short, file-name-safe name of the variant: ``""`` for the empty one, else its steps
    joined, e.g. ``fault=dropout_rate=0.5+plant=kinematic``."""
    label = "+".join("=".join(str(part) for part in step) for step in as_variant(variant))
    safe = re.sub(r"[^A-Za-z0-9_.=+-]", "_", label)
    if safe != label:
        import hashlib

        safe += "-" + hashlib.sha256(label.encode()).hexdigest()[:8]
    return safe


def apply_variant(scenario, variant):
    """``scenario`` with every step of ``variant`` applied in order (a new Scenario)."""
    for step in as_variant(variant):
        scenario = apply_step(scenario, step)
    return scenario


def apply_step(scenario, step):
    """``scenario`` with one variant step applied (see the module docstring)."""
    from dct_drake.scenario import with_commander, with_plant, with_profile

    kind, *arguments = step
    if kind == "plant":
        return with_plant(scenario, arguments[0])
    if kind == "profile":
        return with_profile(scenario, arguments[0])
    if kind == "commander":
        return with_commander(scenario, arguments[0])
    if kind == "noise":
        return with_keypoint_noise(scenario, arguments[0])
    if kind == "fault":
        return apply_fault(scenario, *arguments)
    if kind == "set":
        return with_override(scenario, *arguments)
    raise VariantError(f"variant step {step!r}: unknown kind {kind!r}")


def drop_neutral(scenario, variant):
    """``variant`` without the steps that leave ``scenario`` unchanged (the same typed YAML
    dump), so that e.g. a zero fault level and the base trial are one trial, stored once.

    Every step is checked but a new start (``START_FAULTS``: it always changes the scenario,
    and building it is costly); from the first such step on, or one that raises, the steps are
    kept as given (the worker reports a bad step as the trial's error)."""
    from dct_drake.scenario import scenario_digest

    kept = []
    variant = as_variant(variant)
    digest = scenario_digest(scenario)
    for i, step in enumerate(variant):
        if step[0] == "fault" and step[1] in START_FAULTS:
            return tuple(kept) + variant[i:]
        try:
            changed = apply_step(scenario, step)
        except ValueError:
            return tuple(kept) + variant[i:]
        changed_digest = scenario_digest(changed)
        if changed_digest != digest:
            kept.append(step)
            scenario, digest = changed, changed_digest
    return tuple(kept)


# --- The transforms. -----------------------------------------------------------------------


def with_keypoint_noise(scenario, noise_px):
    """``scenario`` with its perception profile's own keypoint noise at ``noise_px`` (px):
    ``noise.pixel_sigma_px`` (white noise on every keypoint) for ``marker``, the stationary std
    ``learned_keypoints.sigma_px`` of the time-correlated detector error otherwise."""
    noise_px = float(noise_px)
    perception = scenario.perception
    if perception.profile == "marker":
        perception = dc.replace(
            perception, noise=dc.replace(perception.noise, pixel_sigma_px=noise_px))
    else:
        perception = dc.replace(perception, learned_keypoints=dc.replace(
            perception.learned_keypoints, sigma_px=noise_px))
    return dc.replace(scenario, perception=perception)


def override_step(assignment):
    """The variant step ``("set", KEY, VALUE)`` of an ``--override KEY=VALUE`` (VALUE kept as
    text); raises ``scenario.ScenarioError`` for a malformed one."""
    from dct_drake.scenario import override_yaml

    override_yaml([assignment])
    key, _, value = assignment.partition("=")
    return ("set", key.strip(), value.strip())


def with_override(scenario, key, value):
    """``scenario`` with the field at the dotted path ``key`` set to ``value`` (YAML text or a
    number), checked as a scenario file's value is."""
    from dct_drake.scenario import override_yaml, with_overrides

    return with_overrides(scenario, override_yaml([f"{key}={value}"]),
                          where=f"--override {key}={value}")


def _perception(scenario, **fields):
    return dc.replace(scenario, perception=dc.replace(scenario.perception, **fields))


def _y(value):
    """``[0, value, 0]``, a segment's vector along world +y (a float array, as the scenario's
    typed dump wants)."""
    import numpy as np

    return np.array([0.0, float(value), 0.0])


def _with_motion(scenario, segments):
    target = dc.replace(scenario.target, motion=list(scenario.target.motion) + segments)
    return dc.replace(scenario, target=target)


def apply_fault(scenario, axis, level):
    """``scenario`` with the fault ``axis`` at ``level`` (a new Scenario; the input is kept).

    ``target_speed_x_limit``: a 10 cm sideways (+y) move at ``level`` times 0.5 m/s starting at
    1 s. ``target_step_m``: the target jumps ``level`` m sideways (+y) at 1 s.
    ``leave_view_m``: the target moves ``level`` m sideways at 0.25 m/s from 1 s, waits 1 s
    and comes back. A motion fault at level 0 is the scenario unchanged.
    ``near_singular_start``: the start and target of the shipped scenario named ``level``
    (whose start is near a singularity: Jacobian condition number 22, 35, 73 for
    obstacle_beam, obstacle_arc, obstacle_low_wall), without its obstacles, with this
    scenario's target motion, perception and duration. ``near_limit_rad``: the start
    configuration moved along the arm's self-motion (the grasp frame, and so the camera's view
    of the target, unchanged) until a joint is within ``level`` rad of a position limit.
    """
    from dct_drake.scenario import Step, Translate

    if axis == "near_singular_start":
        from dct_drake.models import scenarios_dir
        from dct_drake.scenario import load_scenario

        other = load_scenario(scenarios_dir() / f"{level}.yaml")
        target = dc.replace(
            other.target, motion=list(scenario.target.motion),
            randomization=scenario.target.randomization,
        )
        return dc.replace(
            scenario, robot=other.robot, target=target, grasp_offset=other.grasp_offset,
            demonstration=other.demonstration, obstacles=[],
        )
    if axis not in FAULT_TRANSFORMS:
        raise VariantError(
            f"unknown fault axis {axis!r}; choose from {', '.join(FAULT_TRANSFORMS)}")
    level = float(level)
    if axis in NOISE_FAULTS:
        return _perception(scenario, noise=dc.replace(scenario.perception.noise, **{axis: level}))
    if axis == "latency_s":
        return _perception(scenario, latency_s=level)
    if axis in MOTION_FAULTS and level == 0:
        return scenario
    if axis == "target_speed_x_limit":
        speed = level * CARTESIAN_SPEED_LIMIT_M_S
        return _with_motion(
            scenario, [Translate(t_start=1.0, t_end=1.0 + 0.1 / speed, velocity=_y(speed))])
    if axis == "target_step_m":
        return _with_motion(scenario, [Step(t=1.0, translation=_y(level))])
    if axis == "leave_view_m":
        speed, t_move = 0.25, level / 0.25
        return _with_motion(
            scenario,
            [
                Translate(t_start=1.0, t_end=1.0 + t_move, velocity=_y(speed)),
                Translate(t_start=2.0 + t_move, t_end=2.0 + 2 * t_move, velocity=_y(-speed)),
            ],
        )
    # near_limit_rad
    q = self_motion_start(scenario, level)
    return dc.replace(scenario, robot=dc.replace(scenario.robot, initial_q=q))


def self_motion_start(scenario, limit_distance_rad, *, step_rad=0.01, max_steps=600):
    """The scenario's start moved along the arm's self-motion (null space of the grasp-frame
    Jacobian, with a first-order correction that holds the grasp pose) toward the nearest
    position limit, until a joint is within ``limit_distance_rad`` of it (or the self-motion
    can go no closer). Returns q (rad)."""
    import numpy as np

    from pydrake.multibody.tree import JacobianWrtVariable
    from pydrake.systems.framework import DiagramBuilder

    from dct_drake import models
    from dct_drake.diagram import add_work_cell

    plant = add_work_cell(DiagramBuilder(), scenario).plant
    context = plant.CreateDefaultContext()
    frame = plant.GetFrameByName(models.GRASP_FRAME)
    lower, upper = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
    finite = np.isfinite(lower) & np.isfinite(upper)
    q = np.asarray(scenario.robot.initial_q, dtype=float).copy()
    plant.SetPositions(context, q)
    X_WE0 = frame.CalcPoseInWorld(context)

    def jacobian(q):
        plant.SetPositions(context, q)
        return plant.CalcJacobianSpatialVelocity(
            context, JacobianWrtVariable.kV, frame, np.zeros(3),
            plant.world_frame(), plant.world_frame(),
        )

    def limit_distance(q):
        return np.min(np.minimum(q - lower, upper - q)[finite])

    for _ in range(max_steps):
        if limit_distance(q) <= limit_distance_rad:
            break
        J = jacobian(q)
        J_pinv = np.linalg.pinv(J)
        N = np.eye(len(q)) - J_pinv @ J
        gradient = np.zeros(len(q))
        for i in range(len(q)):
            dq = np.zeros(len(q))
            dq[i] = 1e-5
            gradient[i] = (limit_distance(q + dq) - limit_distance(q - dq)) / 2e-5
        direction = -N @ gradient
        if np.linalg.norm(direction) < 1e-9:
            break
        q = q + step_rad * direction / np.linalg.norm(direction)
        plant.SetPositions(context, q)
        X_WE = frame.CalcPoseInWorld(context)
        # The drift of the first-order null-space step, as a world twist [w; v].
        angle_axis = X_WE0.rotation().multiply(X_WE.rotation().inverse()).ToAngleAxis()
        error = np.concatenate([
            angle_axis.angle() * angle_axis.axis(), X_WE0.translation() - X_WE.translation()
        ])
        q = np.clip(q + J_pinv @ error, lower, upper)
    return q
