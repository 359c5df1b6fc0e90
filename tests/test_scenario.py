"""Scenario schema, loader and validation."""

import dataclasses as dc
from pathlib import Path
import shutil

import numpy as np
import pytest

from pydrake.common.schema import Transform

from dct_drake.primitive import DctParams
from dct_drake.scenario import (
    Rotate,
    Scenario,
    ScenarioError,
    Sine,
    Step,
    Translate,
    disturbance_end_s,
    load_scenario,
    override_yaml,
    scenario_digest,
    scenario_to_yaml,
    with_overrides,
)

SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"
SHIPPED = {
    "translation": "demos/approach.csv",
    "rotation": "demos/approach.csv",
    "mixed_disturbance": "demos/approach.csv",
    "obstacle_arc": "demos/arc_over.csv",
}


def _copy_scenarios(tmp_path):
    """The shipped scenarios in tmp_path, with their demos (the loader validates them)."""
    (tmp_path / "demos").mkdir()
    for name, demo in SHIPPED.items():
        shutil.copy(SCENARIOS / f"{name}.yaml", tmp_path)
        shutil.copy(SCENARIOS / demo, tmp_path / demo)
    return tmp_path


def _assert_same(a, b, path="scenario"):
    """Field-by-field equality of two schema objects (dataclass == fails on numpy arrays)."""
    if dc.is_dataclass(a):
        assert type(a) is type(b), path
        for f in dc.fields(a):
            _assert_same(getattr(a, f.name), getattr(b, f.name), f"{path}.{f.name}")
    elif isinstance(a, list):
        assert len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b)):
            _assert_same(x, y, f"{path}[{i}]")
    elif isinstance(a, Transform):
        assert a.base_frame == b.base_frame, path
        np.testing.assert_array_equal(
            a.GetDeterministicValue().GetAsMatrix4(),
            b.GetDeterministicValue().GetAsMatrix4(),
            err_msg=path,
        )
    elif isinstance(a, np.ndarray):
        np.testing.assert_array_equal(a, b, err_msg=path)
    else:
        assert a == b, path


@pytest.mark.parametrize("name", sorted(SHIPPED))
def test_shipped_scenarios_load_and_are_consistent(tmp_path, name):
    s = load_scenario(_copy_scenarios(tmp_path) / f"{name}.yaml")
    assert s.name == name
    assert s.duration_s == 12.0
    assert s.control_rate_hz == 100.0
    q = np.asarray(s.robot.initial_q)
    assert q.shape == (7,)
    # Within the finite joint limits of joints 2, 4 and 6.
    assert np.all(np.abs(q[[1, 3, 5]]) <= [2.24, 2.57, 2.09])
    assert s.robot.max_joint_speed == pytest.approx(np.pi / 3, abs=1e-4)
    p_WT0 = s.target.initial_pose.GetDeterministicValue().translation()
    # On the table (box centre at half its height) and within reach.
    assert p_WT0[2] == pytest.approx(s.target.size[2] / 2)
    assert 0.5 <= p_WT0[0] <= 0.70
    assert 0.0 < disturbance_end_s(s) <= 5.0
    assert s.demonstration_path.is_absolute()
    assert s.demonstration_path == (tmp_path / SHIPPED[name]).resolve()
    assert s.success.position_tolerance_m == 0.010


def test_shipped_scenario_contents(tmp_path):
    d = _copy_scenarios(tmp_path)
    translation = load_scenario(d / "translation.yaml").target.motion
    assert all(isinstance(m, (Translate, Step)) for m in translation)
    # The reversal: consecutive Translates with opposite velocities.
    reversals = [
        (a, b) for a, b in zip(translation, translation[1:])
        if isinstance(a, Translate) and isinstance(b, Translate) and a.t_end == b.t_start
        and np.dot(a.velocity, b.velocity) < 0
    ]
    assert len(reversals) == 1
    rotation = load_scenario(d / "rotation.yaml").target.motion
    assert all(isinstance(m, (Rotate, Step)) for m in rotation)
    assert all(not np.any(m.translation) for m in rotation if isinstance(m, Step))
    mixed = load_scenario(d / "mixed_disturbance.yaml").target.motion
    assert [type(m) for m in mixed] == [Translate, Rotate, Sine, Step]
    arc = load_scenario(d / "obstacle_arc.yaml")
    assert [o.name for o in arc.obstacles] == ["wall"]
    p_WO = arc.obstacles[0].pose.GetDeterministicValue().translation()
    p_WT = arc.target.initial_pose.GetDeterministicValue().translation()
    # The wall stands on the table between the gripper start (x ~ 0.456) and the target.
    assert p_WO[2] == pytest.approx(arc.obstacles[0].size[2] / 2)
    assert 0.46 < p_WO[0] - arc.obstacles[0].size[0] / 2
    assert p_WO[0] + arc.obstacles[0].size[0] / 2 < p_WT[0] - arc.target.size[0] / 2


def test_shipped_scenarios_with_real_demos():
    missing = [d for d in set(SHIPPED.values()) if not (SCENARIOS / d).exists()]
    if missing:
        pytest.skip(f"demonstrations not generated yet: {missing}")
    for name in SHIPPED:
        assert load_scenario(SCENARIOS / f"{name}.yaml").name == name


def test_round_trip(tmp_path):
    s1 = load_scenario(_copy_scenarios(tmp_path) / "mixed_disturbance.yaml")
    text = scenario_to_yaml(s1)
    (tmp_path / "elsewhere").mkdir()
    dumped = tmp_path / "elsewhere" / "dumped.yaml"
    dumped.write_text(text)
    # The dumped demonstration path is absolute, so the copy loads from anywhere.
    s2 = load_scenario(dumped)
    _assert_same(s1, s2)
    assert scenario_to_yaml(s2) == text
    assert "!Rotate" in text and "!Sine" in text and "!Step" in text
    # Sanity of the helper itself: a changed value is caught.
    s2.target.motion[1].t_end = 4.5
    with pytest.raises(AssertionError, match="motion\\[1\\].t_end"):
        _assert_same(s1, s2)


def test_overrides(tmp_path):
    path = _copy_scenarios(tmp_path) / "mixed_disturbance.yaml"
    # A smoke-test overlay may cut the run short of the disturbances.
    s = load_scenario(
        path, overrides="{duration_s: 2.0, target: {size: [0.05, 0.05, 0.05]}, dct: {k: 50}}"
    )
    assert s.duration_s == 2.0
    np.testing.assert_array_equal(s.target.size, [0.05] * 3)
    # Unnamed fields keep the file's values.
    np.testing.assert_array_equal(
        s.target.initial_pose.GetDeterministicValue().translation(), [0.60, 0.05, 0.03]
    )
    assert len(s.target.motion) == 4
    assert (s.dct.k, s.dct.c) == (50.0, 20.0)
    # A list in the overlay replaces the file's list.
    s = load_scenario(path, overrides="target: {motion: [!Step {t: 1.0}]}")
    assert [type(m) for m in s.target.motion] == [Step]
    assert disturbance_end_s(s) == 1.0
    with pytest.raises(ScenarioError, match=r"mixed_disturbance.yaml \(overrides\): durationn_s"):
        load_scenario(path, overrides="durationn_s: 2.0")


def test_dotted_overrides_set_fields_and_name_bad_ones(tmp_path):
    path = _copy_scenarios(tmp_path) / "mixed_disturbance.yaml"
    text = override_yaml(["perception.noise.extrinsic_bias_position_m=0.003",
                          "perception.noise.extrinsic_bias_angle_rad = 0.0175",
                          "duration_s=2", "target.size=[0.05, 0.05, 0.05]"])
    assert text == ("{duration_s: 2, perception: {noise: {extrinsic_bias_angle_rad: 0.0175, "
                    "extrinsic_bias_position_m: 0.003}}, target: {size: [0.05, 0.05, 0.05]}}")
    s = load_scenario(path, overrides=text)
    noise = s.perception.noise
    assert (noise.extrinsic_bias_position_m, noise.extrinsic_bias_angle_rad) == (0.003, 0.0175)
    assert (s.duration_s, noise.pixel_sigma_px) == (2.0, 0.5)  # The rest as in the file.
    # Applied to a loaded scenario: the same values, the input kept.
    base = load_scenario(path)
    again = with_overrides(base, text)
    _assert_same(again, s)
    assert base.perception.noise.extrinsic_bias_position_m is None
    # Bad assignments, fields and values are named.
    for bad, match in (("perception.noise", "must be KEY=VALUE"),
                       ("=1", "must be KEY=VALUE"), ("a..b=1", "must be KEY=VALUE"),
                       ("duration_s=[1", "not YAML")):
        with pytest.raises(ScenarioError, match=match):
            override_yaml([bad])
    with pytest.raises(ScenarioError, match="inside a value set by another"):
        override_yaml(["a=1", "a.b=2"])
    with pytest.raises(ScenarioError, match="sets a field inside"):
        override_yaml(["a.b=2", "a=1"])
    with pytest.raises(ScenarioError, match=r"perception\.noise\.extrinsic_bias_position_m"):
        with_overrides(base, override_yaml(["perception.noise.extrinsic_bias_position_m=0.1"]))
    with pytest.raises(ScenarioError, match=r"perception\.noise\.extrinsic_bias_angle_rad"):
        load_scenario(path, overrides=override_yaml(
            ["perception.noise.extrinsic_bias_angle_rad=0.3"]))
    with pytest.raises(ScenarioError, match="extrinsic_bias_m"):
        with_overrides(base, override_yaml(["perception.noise.extrinsic_bias_m=0.001"]))


def test_an_unset_calibration_error_leaves_the_scenario_dump_as_it_was(tmp_path):
    """The two calibration fields default to None, which the dump leaves out: the dumps, and
    so the digests that key stored sweep trials, of scenarios without them do not change."""
    path = _copy_scenarios(tmp_path) / "mixed_disturbance.yaml"
    text = scenario_to_yaml(load_scenario(path))
    assert "extrinsic_bias" not in text
    biased = load_scenario(path, overrides=override_yaml(
        ["perception.noise.extrinsic_bias_position_m=0.003"]))
    dumped = scenario_to_yaml(biased)
    assert "extrinsic_bias_position_m: 0.003" in dumped and "extrinsic_bias_angle_rad" not in dumped
    # An explicit null is the default.
    assert load_scenario(path, overrides="perception: {noise: {extrinsic_bias_angle_rad: null}}"
                         ).perception.noise.extrinsic_bias_angle_rad is None


def test_an_unset_optional_tracker_field_leaves_the_scenario_dump_as_it_was(tmp_path):
    """``dct_tracker.eta_confident_sigma_m`` (and ``_radius_m``) default to None (their
    behaviour before the field), which the dump leaves out, as the calibration fields above:
    stored sweep trials keep their digests. Set, they are dumped."""
    path = _copy_scenarios(tmp_path) / "mixed_disturbance.yaml"
    assert "eta_confident" not in scenario_to_yaml(load_scenario(path))
    held = load_scenario(path, overrides=override_yaml(["dct_tracker.eta_confident_sigma_m=0.002"]))
    assert "eta_confident_sigma_m: 0.002" in scenario_to_yaml(held)
    assert scenario_digest(held) != scenario_digest(load_scenario(path))


def test_the_digest_is_the_scenarios_not_its_folders(tmp_path):
    """The same scenario and demonstration in two folders have one digest (a store resumes
    from a checkout elsewhere); a changed demonstration file changes it."""
    one, two = tmp_path / "one", tmp_path / "two"
    for folder in (one, two):
        folder.mkdir()
        _copy_scenarios(folder)
    a, b = (load_scenario(folder / "mixed_disturbance.yaml") for folder in (one, two))
    assert a.demonstration != b.demonstration
    assert scenario_digest(a) == scenario_digest(b)
    demo = two / "demos" / "approach.csv"
    lines = demo.read_text().splitlines()
    demo.write_text("\n".join(lines[:-1]) + "\n")
    assert scenario_digest(load_scenario(two / "mixed_disturbance.yaml")) != scenario_digest(a)


def test_defaults():
    s = Scenario()
    assert s.seed == 0
    assert (s.dct.k, s.dct.c, s.dct.m, s.dct.eta, s.dct.gamma) == (100.0, 20.0, 1.0, 1.0, None)
    assert s.dct.forcing == "decoupled"
    assert disturbance_end_s(s) == 0.0
    X_TG = s.grasp_offset.GetDeterministicValue()
    np.testing.assert_allclose(X_TG.translation(), [0.0, 0.0, 0.10])
    np.testing.assert_allclose(X_TG.rotation().col(2), [0.0, 0.0, -1.0], atol=1e-15)


def test_dct_section_is_the_primitive_params(tmp_path):
    assert Scenario().dct == DctParams()
    s = load_scenario(_write(tmp_path, dct="{k: 64.0, c: 16.0, gamma: 2.0, num_basis: 30}"))
    assert type(s.dct) is DctParams
    assert s.dct == DctParams(k=64.0, c=16.0, gamma=2.0, num_basis=30)
    s = load_scenario(_write(tmp_path, dct="{gamma: null, forcing: classic}"))
    assert s.dct == DctParams(forcing="classic")


_BASE = {
    "name": "x",
    "duration_s": "15.0",
    "control_rate_hz": "100.0",
    "robot": "{initial_q: [0.0, 0.26, 3.14, -2.27, 0.0, 0.96, 1.57], max_joint_speed: 1.0}",
    "target": (
        "{initial_pose: {translation: [0.6, 0.0, 0.03]}, size: [0.06, 0.06, 0.06], motion: ["
        "!Translate {t_start: 0.0, t_end: 1.0, velocity: [0.0, 0.01, 0.0]}, "
        "!Rotate {t_start: 1.0, t_end: 2.0, angular_velocity_deg: [0.0, 0.0, 5.0]}, "
        "!Sine {t_start: 0.0, t_end: 2.0, amplitude: [0.01, 0.0, 0.0], frequency_hz: 1.0}, "
        "!Step {t: 3.0, translation: [0.0, -0.01, 0.0]}]}"
    ),
    "grasp_offset": "{translation: [0.0, 0.0, 0.1], rotation: !Rpy {deg: [180, 0, 0]}}",
    "demonstration": "demos/approach.csv",
    "obstacles": "[{name: wall, size: [0.04, 0.3, 0.2], pose: {translation: [0.45, 0.0, 0.1]}}]",
    "success": "{position_tolerance_m: 0.01, orientation_tolerance: 0.05}",
}


def _write(tmp_path, **changes):
    """A scenario file x.yaml from _BASE with some top-level entries replaced (None drops)."""
    entries = {**_BASE, **changes}
    (tmp_path / "demos").mkdir(exist_ok=True)
    shutil.copy(SCENARIOS / "demos" / "approach.csv", tmp_path / "demos" / "approach.csv")
    path = tmp_path / "x.yaml"
    path.write_text("".join(f"{k}: {v}\n" for k, v in entries.items() if v is not None))
    return path


def test_base_file_is_valid(tmp_path):
    s = load_scenario(_write(tmp_path))
    assert disturbance_end_s(s) == 3.0


def _target(motion="[]", size="[0.06, 0.06, 0.06]", pose="{translation: [0.6, 0.0, 0.03]}"):
    return f"{{initial_pose: {pose}, size: {size}, motion: {motion}}}"


_BAD = [
    # (replaced entries, field named in the message, problem in the message)
    (dict(durration_s="3.0"), "durration_s", "unknown"),
    (dict(robot="{initial_q: [0, 0, 0, 0, 0, 0, 0], speed: 1.0}"), "robot.speed", "unknown"),
    (dict(target=_target(motion="[!Translate {t_start: 0, t_end: 1, vel: [0, 0, 0]}]")),
     r"target.motion\[0\].vel", "unknown"),
    (dict(target=_target(motion="[!Spin {t_start: 0}]")), r"target.motion\[0\]", "Spin"),
    (dict(duration_s="fifteen"), "duration_s", "fifteen"),
    (dict(control_rate_hz="[100]"), "control_rate_hz", "not a number"),
    (dict(seed="0.5"), "seed", "not a whole number"),
    (dict(target=_target(pose="{translation: [0.6, 0.0]}")), r"target.initial_pose.translation", "must have 3 entries"),
    (dict(name='""'), "name", "empty"),
    (dict(duration_s="0.0"), "duration_s", r"out of range; allowed \(0, 600\] s"),
    (dict(duration_s="-1.0"), "duration_s", "out of range"),
    (dict(duration_s=".nan"), "duration_s", "not finite"),
    (dict(control_rate_hz="0"), "control_rate_hz", r"allowed \[10, 1000\] Hz"),
    (dict(control_rate_hz="-100"), "control_rate_hz", "out of range"),
    (dict(robot="{initial_q: [0, 0, 0, 0, 0, 0]}"), "robot.initial_q", "7 entries"),
    (dict(robot="{max_joint_speed: 0.0}"), "robot.max_joint_speed", r"allowed \(0, 1.2218\] rad/s"),
    (dict(robot="{max_joint_speed: -1.0}"), "robot.max_joint_speed", "out of range"),
    (dict(target=_target(size="[0.06, 0.0, 0.06]")), "target.size", r"allowed \[0.005, 0.5\] m"),
    (dict(target=_target(size="[0.06, -0.06, 0.06]")), "target.size", r"allowed \[0.005, 0.5\] m"),
    (dict(target=_target(size="[0.06, 0.06]")), "target.size", "3 entries"),
    (dict(target=_target(motion="[!Translate {t_start: 1.0, t_end: 0.5}]")),
     r"target.motion\[0\].t_end", r"\(0.5\) is before t_start \(1.0\)"),
    (dict(target=_target(motion="[!Step {t: 1}, !Rotate {t_start: 1.0, t_end: 0.5}]")),
     r"target.motion\[1\].t_end", r"\(0.5\) is before t_start \(1.0\)"),
    (dict(target=_target(motion="[!Sine {t_start: 0, t_end: 1, frequency_hz: 0}]")),
     r"target.motion\[0\].frequency_hz", r"allowed \(0, 10\] Hz"),
    (dict(target=_target(motion="[!Translate {t_start: 0, t_end: 1, velocity: [1, 2]}]")),
     r"target.motion\[0\].velocity", "3 entries"),
    (dict(target=_target(motion="[!Step {t: -1.0}]")), r"target.motion\[0\].t", r"allowed \[0, 3600\] s"),
    (dict(demonstration="demos/missing.csv"), "demonstration", "not found"),
    (dict(demonstration=None), "demonstration", "must name"),
    (dict(obstacles="[{name: wall, size: [0.04, 0.0, 0.2]}]"), r"obstacles\[0\].size", "out of range"),
    (dict(obstacles="[{size: [0.04, 0.3, 0.2]}]"), r"obstacles\[0\].name", "empty"),
    (dict(obstacles="[{name: a}, {name: a}]"), r"obstacles\[1\].name", "twice"),
    (dict(success="{position_tolerance_m: 0.0}"), "success.position_tolerance_m", r"allowed \(0, 0.1\] m"),
    (dict(success="{orientation_tolerance: -0.1}"), "success.orientation_tolerance", "out of range"),
    (dict(dct="{k: 0.0}"), "dct.k", "out of range"),
    (dict(dct="{eta: -1.0}"), "dct.eta", r"allowed \[0.1, 10\]"),
    (dict(dct="{num_basis: 1}"), "dct.num_basis", r"allowed \[2, 500\]"),
    (dict(dct="{gamma: 0.0}"), "dct.gamma", "out of range"),
    (dict(dct="{width_scale: -0.5}"), "dct.width_scale", "out of range"),
    (dict(dct="{forcing: magic}"), "dct.forcing", "allowed one of decoupled, classic"),
]


@pytest.mark.parametrize("changes, field, problem", _BAD)
def test_bad_input_names_file_and_field(tmp_path, changes, field, problem):
    path = _write(tmp_path, **changes)
    with pytest.raises(ScenarioError, match=rf"x\.yaml: {field}(?!\w).*{problem}") as info:
        load_scenario(path)
    assert isinstance(info.value, ValueError)
    assert str(info.value).startswith(str(path))


def test_bad_yaml_syntax_and_missing_file(tmp_path):
    path = tmp_path / "broken.yaml"
    path.write_text("name: [unclosed\n")
    with pytest.raises(ScenarioError, match="broken.yaml"):
        load_scenario(path)
    with pytest.raises(ScenarioError, match="nowhere.yaml: scenario file not found"):
        load_scenario(tmp_path / "nowhere.yaml")


def test_with_profile_overrides_the_perception_profile():
    from dct_drake.scenario import with_profile

    scenario = load_scenario(SCENARIOS / "mixed_disturbance.yaml")
    learned = with_profile(scenario, "learned_keypoints")
    assert learned.perception.profile == "learned_keypoints"
    assert scenario.perception.profile == "marker"
    assert with_profile(scenario, None) is scenario
    with pytest.raises(ScenarioError, match="profile"):
        with_profile(scenario, "sonar")


def test_the_goal_filter_section_reaches_the_filter_and_its_counts_are_checked(tmp_path):
    from dct_drake.systems.goal_estimation import goal_filter_factory

    path = _copy_scenarios(tmp_path) / "mixed_disturbance.yaml"
    made = goal_filter_factory(load_scenario(path).goal_filter)()
    assert (made.disagreement_frames, made.min_steady_frames) == (5, 30)
    s = load_scenario(path, overrides=override_yaml(["goal_filter.min_steady_frames=12",
                                                     "goal_filter.disagreement_frames=8"]))
    made = goal_filter_factory(s.goal_filter)()
    assert (made.disagreement_frames, made.min_steady_frames) == (8, 12)
    for bad in ("0", "2.5", "301"):
        with pytest.raises(ScenarioError, match="goal_filter.min_steady_frames"):
            load_scenario(path, overrides=f"goal_filter: {{min_steady_frames: {bad}}}")
