"""Bad inputs to ``dct-drake``: every one exits 2 with ONE short line naming the file (or flag),
the field (or CSV line and column) and the allowed range, before anything is built.

Each case runs the command line in-process (``main([...])``); a fixture replaces the trial,
the diagram builder, the verification and the bench sweep by functions that fail the test,
so a case passes only if the input was refused before any of them ran. A few cases run the
real console entry point in a subprocess. The good inputs (every shipped scenario, demo and
the paper suite) are checked to pass the same validation.
"""

from pathlib import Path
import shutil
import subprocess
import sys

import numpy as np
import pytest

from dct_drake import validation
from dct_drake.cli import main
from dct_drake.demos import load_demonstration
from dct_drake.models import gen3_joint_limits, scenarios_dir
from dct_drake.scenario import ScenarioError, input_ranges_markdown, load_scenario

SCENARIOS = scenarios_dir()
DEMO = SCENARIOS / "demos" / "approach.csv"
MAX_STDERR = 2000


class _Ran(Exception):
    """Raised by the stand-ins: something past validation was reached."""


@pytest.fixture(autouse=True)
def nothing_runs(monkeypatch):
    """Replaces everything that builds or runs a trial, a verification or a sweep."""
    import dct_drake.analysis.report as report
    import dct_drake.sweep.cli as sweep_cli
    import dct_drake.diagram as diagram
    import dct_drake.trial as trial

    def ran(*args, **kwargs):
        raise _Ran("validation let the input through")

    monkeypatch.setattr(trial, "simulate_trial", ran)
    monkeypatch.setattr(diagram, "build_tracking_diagram", ran)
    monkeypatch.setattr(report, "run_verification", ran)
    monkeypatch.setattr(sweep_cli, "run_bench", ran)


def _assert_refused(capsys, argv, *needles):
    """``main(argv)`` exits 2 with one short line on stderr that holds every needle."""
    code = main([str(a) for a in argv])
    captured = capsys.readouterr()
    err = captured.err
    assert code == 2, err
    assert "Traceback" not in err
    assert len(err) < MAX_STDERR, len(err)
    assert err.count("\n") == 1 and err.endswith("\n"), err
    for needle in needles:
        assert needle in err, (needle, err)
    return err


# --- A small valid scenario and a way to break it. -----------------------------------------

_GOOD = {
    "name": "probe",
    "duration_s": "12.0",
    "control_rate_hz": "100.0",
    "seed": "0",
    "robot": "{initial_q: [-0.004, 0.102, 3.151, -1.538, -0.004, -1.185, 1.564], "
             "max_joint_speed: 1.0472}",
    "target": "{initial_pose: {translation: [0.60, 0.05, 0.03], rotation: !Rpy {deg: [0, 0, 0]}},"
              " size: [0.06, 0.06, 0.06], motion: [!Translate {t_start: 0.0, t_end: 2.5, "
              "velocity: [0.0, 0.04, 0.0]}]}",
    "grasp_offset": "{translation: [0.0, 0.0, 0.10], rotation: !Rpy {deg: [180, 0, 0]}}",
    "demonstration": str(DEMO),
}


def _target(pose="{translation: [0.60, 0.05, 0.03]}", motion="[]", size="[0.06, 0.06, 0.06]"):
    return f"{{initial_pose: {pose}, size: {size}, motion: {motion}}}"


def _write(tmp_path, filename="bad.yaml", prefix="", suffix="", **changes):
    """The good scenario with top-level entries replaced (None drops one) as ``filename``."""
    entries = {**_GOOD, **changes}
    text = prefix + "".join(f"{k}: {v}\n" for k, v in entries.items() if v is not None) + suffix
    path = tmp_path / filename
    path.write_text(text)
    return path


def _csv(tmp_path, lines, name="demo.csv"):
    path = tmp_path / name
    path.write_text("\n".join(lines) + "\n")
    return path


HEADER = "t,x,y,z,rx,ry,rz"


def _rows(n=50, dt=0.01, x=lambda i: 0.001 * i):
    return [f"{i * dt:.6g},{x(i):.6g},0,0,0,0,0" for i in range(n)]


def _alias_bomb(levels):
    lines = ["_a: &a [1, 1, 1, 1, 1, 1, 1, 1, 1, 1]"]
    names = "abcdefghijkl"
    for prev, name in zip(names, names[1:levels]):
        lines.append(f"_{name}: &{name} [" + ", ".join([f"*{prev}"] * 10) + "]")
    return "\n".join(lines) + "\n", names[levels - 1]


# --- Scenario YAML cases: (changes to _GOOD, field named, allowed range named). -------------

SCENARIO_CASES = {
    # Rates that used to hang or compute metrics from one sample.
    "control_rate_1e5": (dict(control_rate_hz="1e5"), "control_rate_hz", "[10, 1000] Hz"),
    "control_rate_1e9": (dict(control_rate_hz="1.0e9"), "control_rate_hz", "[10, 1000] Hz"),
    "control_rate_0.1": (dict(control_rate_hz="0.1"), "control_rate_hz", "[10, 1000] Hz"),
    "control_rate_nan": (dict(control_rate_hz=".nan"), "control_rate_hz", "not finite"),
    "control_rate_text": (dict(control_rate_hz="fast"), "control_rate_hz", "not a number"),
    "frame_rate_1e9": (dict(perception="{frame_rate_hz: 1e9}"), "perception.frame_rate_hz",
                       "[1, 120] Hz"),
    "frame_rate_0": (dict(perception="{frame_rate_hz: 0}"), "perception.frame_rate_hz",
                     "[1, 120] Hz"),
    "duration_too_short": (dict(duration_s="0.05"), "duration_s", "allowed 10 to 60000 ticks"),
    "too_many_ticks": (dict(duration_s="300", control_rate_hz="1000"), "duration_s",
                       "allowed 10 to 60000 ticks"),
    "duration_1e9": (dict(duration_s="1.0e9"), "duration_s", "(0, 600] s"),
    "duration_inf": (dict(duration_s=".inf"), "duration_s", "not finite"),
    # Perception that can never deliver a frame.
    "latency_over_duration": (dict(duration_s="0.5", perception="{latency_s: 0.6}"),
                              "perception.latency_s", "latency_s < duration_s"),
    "latency_10s": (dict(perception="{latency_s: 10}"), "perception.latency_s", "[0, 1] s"),
    "dropout_0.999999": (dict(perception="{noise: {dropout_rate: 0.999999}}"),
                         "perception.noise.dropout_rate", "[0, 0.9]"),
    "no_expected_frame": (dict(duration_s="0.5", perception="{frame_rate_hz: 1, "
                                                           "noise: {dropout_rate: 0.9}, "
                                                           "latency_s: 0.1, lost_timeout_s: 2}"),
                          "perception.noise.dropout_rate", "at least 1"),
    "lost_between_frames": (dict(perception="{lost_timeout_s: 0.01}"),
                            "perception.lost_timeout_s", "1 / frame_rate_hz"),
    "outlier_rate": (dict(perception="{noise: {outlier_rate: 0.9}}"),
                     "perception.noise.outlier_rate", "[0, 0.5]"),
    "principal_point_off_image": (dict(perception="{intrinsics: {cx: 5000}}"),
                                  "perception.intrinsics.cx", "[0, 640] px"),
    "fault_kind": (dict(perception="{faults: [{kind: boom}]}"), "perception.faults[0].kind",
                   "allowed one of nan"),
    "fault_window": (dict(perception="{faults: [{kind: nan, t_start: 2, t_end: 1}]}"),
                     "perception.faults[0].t_end", "t_end >= t_start"),
    "perception_mode": (dict(perception="{mode: lidar}"), "perception.mode", "camera"),
    # The rendered camera's knobs.
    "rendered_light_intensity": (dict(perception="{mode: rendered, rendered: "
                                                 "{light_intensity: 50}}"),
                                 "perception.rendered.light_intensity", "[0, 5]"),
    "rendered_light_direction_zero": (dict(perception="{mode: rendered, rendered: "
                                                      "{light_direction: [0, 0, 0]}}"),
                                      "perception.rendered.light_direction", "norm (0, 1000]"),
    "rendered_light_colour": (dict(perception="{mode: rendered, rendered: "
                                              "{light_color: [1, 2, 1]}}"),
                              "perception.rendered.light_color", "[0, 1]"),
    "rendered_exposure_zero": (dict(perception="{mode: rendered, rendered: {exposure_gain: 0}}"),
                               "perception.rendered.exposure_gain", "[0.01, 20]"),
    "rendered_noise_nan": (dict(perception="{mode: rendered, rendered: "
                                           "{image_noise_std: .nan}}"),
                           "perception.rendered.image_noise_std", "not finite"),
    "rendered_clutter_many": (dict(perception="{mode: rendered, rendered: {clutter_boxes: 500}}"),
                              "perception.rendered.clutter_boxes", "[0, 20]"),
    "rendered_marker_grid": (dict(perception="{mode: rendered, rendered: {marker_grid: 5}}"),
                             "perception.rendered.marker_grid", "[1, 4]"),
    "rendered_occluder_frame": (dict(perception="{mode: rendered, rendered: {occluders: "
                                                "[{frame: gripper}]}}"),
                                "perception.rendered.occluders[0].frame", "world, target"),
    "rendered_occluder_far": (dict(perception="{mode: rendered, rendered: {occluders: "
                                              "[{pose: {translation: [0, 9, 0]}}]}}"),
                              "perception.rendered.occluders[0].pose.translation",
                              "|x|, |y| <= 1.5 m"),
    "rendered_unknown_knob": (dict(perception="{mode: rendered, rendered: {brightness: 2}}"),
                              "perception.rendered.brightness", "unknown field"),
    "rendered_learned_profile": (dict(perception="{mode: rendered, profile: learned_keypoints}"),
                                 "perception.profile", "allowed marker"),
    # The arm: limits read from the URDF.
    "initial_q_joint4": (dict(robot="{initial_q: [0, 0.1, 3.1, -2.9, 0, -1.1, 1.5]}"),
                         "robot.initial_q[3]", "[-2.57, 2.57] rad"),
    "initial_q_joint2": (dict(robot="{initial_q: [0, 2.5, 3.1, -1.5, 0, -1.1, 1.5]}"),
                         "robot.initial_q[1]", "[-2.24, 2.24] rad"),
    "initial_q_continuous": (dict(robot="{initial_q: [100, 0.1, 3.1, -1.5, 0, -1.1, 1.5]}"),
                             "robot.initial_q[0]", "[-6.283, 6.283] rad"),
    "initial_q_six": (dict(robot="{initial_q: [0, 0.1, 3.1, -1.5, 0, -1.1]}"),
                      "robot.initial_q", "7 entries"),
    "initial_q_nan": (dict(robot="{initial_q: [0, .nan, 3.1, -1.5, 0, -1.1, 1.5]}"),
                      "robot.initial_q[1]", "not finite"),
    "max_joint_speed_100": (dict(robot="{max_joint_speed: 100}"), "robot.max_joint_speed",
                            "(0, 1.2218] rad/s"),
    "max_joint_speed_1.3": (dict(robot="{max_joint_speed: 1.3}"), "robot.max_joint_speed",
                            "(0, 1.2218] rad/s"),
    # Poses.
    "rpy_nan": (dict(target=_target(pose="{translation: [0.6, 0, 0.03], "
                                         "rotation: !Rpy {deg: [.nan, 0, 0]}}")),
                "target.initial_pose.rotation.deg[0]", "not finite"),
    "grasp_rpy_inf": (dict(grasp_offset="{rotation: !Rpy {deg: [180, .inf, 0]}}"),
                      "grasp_offset.rotation.deg[1]", "not finite"),
    "pose_as_six_numbers": (dict(target=_target(pose="[0.6, 0.05, 0.03, 0, 0, 0]")),
                            "target.initial_pose", "{translation: [x, y, z]"),
    "translation_two_numbers": (dict(target=_target(pose="{translation: [0.6, 0.05]}")),
                                "target.initial_pose.translation", "3 entries"),
    "rotation_untagged": (dict(target=_target(pose="{rotation: {deg: [0, 0, 0]}}")),
                          "target.initial_pose.rotation", "!Rpy"),
    "rotation_random": (dict(target=_target(pose="{rotation: !Uniform {}}")),
                        "target.initial_pose.rotation", "!Rpy"),
    "angle_axis_zero_axis": (dict(grasp_offset="{rotation: !AngleAxis {angle_deg: 10, "
                                               "axis: [0, 0, 0]}}"),
                             "grasp_offset.rotation", "is not a rotation"),
    "angle_axis_huge_axis": (dict(target=_target(pose="{rotation: !AngleAxis {angle_deg: 10, "
                                                     "axis: [1e300, 1e300, 0]}}")),
                             "target.initial_pose.rotation", "non-zero axis"),
    "grasp_offset_far": (dict(grasp_offset="{translation: [0, 0, 3]}"),
                         "grasp_offset.translation", "norm <= 0.5 m"),
    # The target and the table.
    "target_in_table": (dict(target=_target(pose="{translation: [0.6, 0.05, 0.0]}")),
                        "target.initial_pose", "z >= 0 (table top)"),
    "target_tilted_into_table": (
        dict(target=_target(pose="{translation: [0.6, 0.05, 0.03], "
                                 "rotation: !Rpy {deg: [45, 0, 0]}}")),
        "target.initial_pose", "z >= 0 (table top)"),
    "target_moves_into_table": (
        dict(target=_target(motion="[!Translate {t_start: 0, t_end: 2, "
                                   "velocity: [0, 0, -0.1]}]")),
        "target.motion", "z >= 0 (table top)"),
    "target_rolls_into_table": (
        dict(target=_target(motion="[!Rotate {t_start: 0, t_end: 1, "
                                   "angular_velocity_deg: [45, 0, 0]}]")),
        "target.motion", "z >= 0 (table top)"),
    "target_leaves_work_cell": (
        dict(target=_target(motion="[!Translate {t_start: 0, t_end: 10, "
                                   "velocity: [1, 0, 0]}]")),
        "target.motion", "|x|, |y| <= 1.5 m"),
    "target_far_away": (dict(target=_target(pose="{translation: [60, 0, 0.03]}")),
                        "target.initial_pose.translation", "|x|, |y| <= 1.5 m"),
    "target_size_zero": (dict(target=_target(size="[0.06, 0, 0.06]")), "target.size",
                         "[0.005, 0.5] m"),
    "velocity_100": (dict(target=_target(motion="[!Translate {t_end: 1, "
                                                "velocity: [100, 0, 0]}]")),
                     "target.motion[0].velocity", "norm [0, 2] m/s"),
    "sine_1e6_hz": (dict(target=_target(motion="[!Sine {t_end: 1, frequency_hz: 1.0e6}]")),
                    "target.motion[0].frequency_hz", "(0, 10] Hz"),
    "step_at_inf": (dict(target=_target(motion="[!Step {t: .inf}]")), "target.motion[0].t",
                    "not finite"),
    "segment_backwards": (dict(target=_target(motion="[!Rotate {t_start: 2, t_end: 1}]")),
                          "target.motion[0].t_end", "t_end >= t_start"),
    "too_many_segments": (dict(target=_target(motion="[" + ", ".join(["!Step {t: 1}"] * 101)
                                                     + "]")),
                          "target.motion", "at most 100"),
    "unknown_segment": (dict(target=_target(motion="[!Teleport {t: 1}]")), "target.motion[0]",
                        "!Translate"),
    "speed_scale_1": (dict(target=_target() [:-1] + ", randomization: {speed_scale: 1.0}}"),
                      "target.randomization.speed_scale", "[0, 1)"),
    # Other fields.
    "seed_negative": (dict(seed="-1"), "seed", "[0, 2147483647]"),
    "seed_huge": (dict(seed=str(2**40)), "seed", "[0, 2147483647]"),
    "seed_fraction": (dict(seed="0.5"), "seed", "whole number"),
    "name_path": (dict(name="../../etc"), "name", "A-Z a-z 0-9"),
    "name_empty": (dict(name='""'), "name", "must not be empty"),
    "method_unknown": (dict(method="teleport"), "method", "allowed one of"),
    "category_typo": (dict(category="mixd"), "category",
                      'allowed one of "", translation, rotation'),
    "dct_k_inf": (dict(dct="{k: .inf}"), "dct.k", "not finite"),
    "dct_num_basis": (dict(dct="{num_basis: 1000000}"), "dct.num_basis", "[2, 500]"),
    "dct_eta_zero": (dict(dct="{eta: 0}"), "dct.eta", "[0.1, 10]"),
    "unknown_field": (dict(duration_s=None, durration_s="12.0"), "durration_s", "unknown field"),
    "nested_unknown_field": (dict(robot="{speed: 1}"), "robot.speed", "unknown field"),
    "too_many_obstacles": (dict(obstacles="[" + ", ".join(
        f"{{name: o{i}, pose: {{translation: [0.3, 0.5, 0.1]}}}}" for i in range(21)) + "]"),
        "obstacles", "at most 20"),
    "obstacle_far": (dict(obstacles="[{name: w, pose: {translation: [0, 90, 0]}}]"),
                     "obstacles[0].pose.translation", "|x|, |y| <= 1.5 m"),
    "obstacle_name_spaces": (dict(obstacles="[{name: 'a b ', pose: {translation: [0.3, 0.5, "
                                            "0.1]}}]"),
                             "obstacles[0].name", "A-Z a-z 0-9"),
    "obstacle_twice": (dict(obstacles="[{name: w, pose: {translation: [0.3, 0.5, 0.1]}}, "
                                      "{name: w, pose: {translation: [0.3, -0.5, 0.1]}}]"),
                       "obstacles[1].name", "twice"),
    # Moving obstacles (obstacles[].motion, .randomization).
    "obstacle_motion_fast": (dict(obstacles="[{name: w, pose: {translation: [0.3, 0.5, 0.1]}, "
                                            "motion: [!Translate {t_end: 1, velocity: [3, 0, 0]}]}]"),
                             "obstacles[0].motion[0].velocity", "[0, 2] m/s"),
    "obstacle_motion_window": (dict(obstacles="[{name: w, pose: {translation: [0.3, 0.5, 0.1]}, "
                                              "motion: [!Sine {t_start: 2, t_end: 1}]}]"),
                               "obstacles[0].motion[0].t_end", "t_end >= t_start"),
    "obstacle_motion_leaves": (dict(obstacles="[{name: w, pose: {translation: [0.3, 0.5, 0.1]}, "
                                              "motion: [!Translate {t_end: 5, velocity: [0, 1, 0]}]}]"),
                               "obstacles[0].motion", "the work cell"),
    "obstacle_motion_many": (dict(obstacles="[{name: w, pose: {translation: [0.3, 0.5, 0.1]}, "
                                            "motion: [" + ", ".join(["!Step {t: 1}"] * 101)
                                            + "]}]"),
                             "obstacles[0].motion", "at most 100"),
    "obstacle_randomization": (dict(obstacles="[{name: w, pose: {translation: [0.3, 0.5, 0.1]}, "
                                              "randomization: {speed_scale: 1.0}}]"),
                               "obstacles[0].randomization.speed_scale", "[0, 1)"),
    "obstacle_coupling_type": (dict(dct_tracker="{obstacle_coupling: maybe}"),
                               "dct_tracker.obstacle_coupling", ""),
    "tolerance_zero": (dict(success="{position_tolerance_m: 0}"),
                       "success.position_tolerance_m", "(0, 0.1] m"),
    "demonstration_missing": (dict(demonstration=None), "demonstration", "must name"),
    "demonstration_not_found": (dict(demonstration="nowhere.csv"), "nowhere.csv", "not found"),
}


@pytest.mark.parametrize("case", sorted(SCENARIO_CASES))
def test_bad_scenario_field(tmp_path, capsys, case):
    changes, field, allowed = SCENARIO_CASES[case]
    path = _write(tmp_path, **changes)
    _assert_refused(capsys, ["run", path, "--out", tmp_path / "out"], "bad.yaml", field, allowed)
    assert not (tmp_path / "out").exists()  # Nothing is created for a bad scenario.


# --- The raw file: encoding, size, YAML structure. -----------------------------------------


def _raw_case(tmp_path, case):
    path = tmp_path / "bad.yaml"
    good = _write(tmp_path, filename="good.yaml").read_text()
    if case == "non_utf8":
        path.write_bytes(good.encode().replace(b"probe", b"pr\xff\xfebe"))
        return path, ("line 1", "not UTF-8")
    if case == "nul_byte":
        path.write_bytes(good.encode() + b"description: a\x00b\n")
        return path, ("NUL",)
    if case == "too_large":
        path.write_text(good + "# padding\n" * 8000)
        return path, (f"at most {validation.MAX_SCENARIO_BYTES}",)
    if case == "huge_sparse":
        with open(path, "wb") as f:
            f.truncate(5 * 2**30)  # 5 GiB that take no disk space.
        return path, (f"at most {validation.MAX_SCENARIO_BYTES}",)
    if case == "alias_bomb":
        bomb, last = _alias_bomb(9)  # 10^9 scalars once expanded.
        path.write_text(bomb + good.replace("target:", f"target: {{motion: *{last}}}\n_t:"))
        return path, ("line", "2000 YAML nodes after expanding aliases")
    if case == "alias_bomb_small":
        bomb, last = _alias_bomb(4)  # 10^4 scalars once expanded: still too many.
        path.write_text(bomb + good.replace("target:", f"target: {{motion: *{last}}}\n_t:"))
        return path, ("expanding aliases",)
    if case == "deep_nesting":
        path.write_text(good + "description: " + "[" * 30 + "]" * 30 + "\n")
        return path, ("nested deeper than 20",)
    if case == "duplicate_key":
        path.write_text(good + "duration_s: 3.0\n")
        return path, ("line 9, column 1", "duplicate key 'duration_s'")
    if case == "duplicate_nested_key":
        path.write_text(good.replace("max_joint_speed: 1.0472", "max_joint_speed: 1.0472, "
                                                               "max_joint_speed: 0.5"))
        return path, ("line 5", "duplicate key 'max_joint_speed'")
    if case == "two_documents":
        path.write_text(good + "---\nname: other\n")
        return path, ("more than one YAML document",)
    if case == "syntax_error":
        path.write_text(good + "description: [unclosed\n")
        return path, ("line", "YAML syntax error")
    if case == "list_key":
        path.write_text(good + "[a, b]: 1\n")
        return path, ("mapping key must be a plain name",)
    if case == "root_is_a_list":
        path.write_text("- 1\n- 2\n")
        return path, ("must be a mapping",)
    if case == "directory":
        path.mkdir()
        return path, ("not a regular file",)
    if case == "missing":
        return tmp_path / "missing.yaml", ("missing.yaml", "not found")
    raise KeyError(case)


RAW_CASES = ["non_utf8", "nul_byte", "too_large", "huge_sparse", "alias_bomb",
             "alias_bomb_small", "deep_nesting", "duplicate_key", "duplicate_nested_key",
             "two_documents", "syntax_error", "list_key", "root_is_a_list", "directory",
             "missing"]


@pytest.mark.parametrize("case", RAW_CASES)
def test_bad_scenario_file(tmp_path, capsys, case):
    path, needles = _raw_case(tmp_path, case)
    _assert_refused(capsys, ["run", path, "--out", tmp_path / "out"], path.name, *needles)


def test_alias_expansion_is_counted_without_building_it():
    bomb, last = _alias_bomb(2)
    # The root, then each key and its value: *b names 111 nodes (1 + 10 x (1 + 10)).
    count = validation.check_yaml_text(bomb + f"x: *{last}\n", where="w")
    assert count == 1 + (1 + 11) + (1 + 111) + (1 + 111)
    # The 17th *b passes 2000 nodes: 1 + 12 + 112 + 2 + 17 x 111 = 2014; it is at column
    # 5 + 4 x 16 = 69 of line 3.
    aliases = ", ".join([f"*{last}"] * 20)
    with pytest.raises(validation.InputError, match="w: line 3, column 69: more than 2000"):
        validation.check_yaml_text(bomb + f"x: [{aliases}]\n", where="w")


# --- Demonstrations, through the scenario that names them. ---------------------------------


def _demo_case(tmp_path, case):
    rows = _rows()
    if case == "passwd":
        return Path("/etc/passwd"), ("/etc/passwd", ".csv file")
    if case == "not_csv_suffix":
        path = tmp_path / "demo.txt"
        path.write_text("\n".join([HEADER, *rows]) + "\n")
        return path, ("demo.txt", ".csv file")
    if case == "directory":
        (tmp_path / "dir.csv").mkdir()
        return tmp_path / "dir.csv", ("dir.csv", "not a regular file")
    if case == "passwd_as_csv":
        path = tmp_path / "passwd.csv"
        shutil.copy("/etc/passwd", path)
        return path, ("line 1", "missing header")
    if case == "empty":
        return _csv(tmp_path, []), ("line 1", "missing header")
    if case == "wrong_header":
        return _csv(tmp_path, ["t,x,y,z,qw,qx,qy", *rows]), ("line 1", "missing header")
    if case == "column_count":
        return _csv(tmp_path, [HEADER, *rows[:4], "0.04,0,0,0,0,0", *rows[5:]]), (
            "line 6", "wrong column count")
    if case == "not_a_number":
        return _csv(tmp_path, [HEADER, *rows[:6], "0.06,0,abc,0,0,0,0", *rows[7:]]), (
            "line 8", "column 'y'", "not a number")
    if case == "nan":
        return _csv(tmp_path, [HEADER, *rows[:2], "0.02,0,0,nan,0,0,0", *rows[3:]]), (
            "line 4", "column 'z'", "not finite")
    if case == "inf":
        return _csv(tmp_path, [HEADER, *rows[:9], "0.09,0,0,0,0,-inf,0", *rows[10:]]), (
            "line 11", "column 'ry'", "not finite")
    if case == "huge_value":
        return _csv(tmp_path, [HEADER, *rows[:3], "0.03,1e300,0,0,0,0,0", *rows[4:]]), (
            "line 5", "column 'x'", "[-2, 2] m")
    if case == "huge_rotation":
        return _csv(tmp_path, [HEADER, *rows[:3], "0.03,0,0,0,0,0,100", *rows[4:]]), (
            "line 5", "norm <= 2 pi rad")
    if case == "non_increasing_time":
        return _csv(tmp_path, [HEADER, *rows[:5], "0.04,0,0,0,0,0,0", *rows[6:]]), (
            "line 7", "non-increasing time")
    if case == "too_few_samples":
        return _csv(tmp_path, [HEADER, *rows[:9]]), ("line 10", "too few samples")
    if case == "one_nanosecond":
        return _csv(tmp_path, [HEADER, *_rows(20, dt=1e-9 / 19)]), ("lasts", "[0.1, 60] s")
    if case == "too_sparse":
        return _csv(tmp_path, [HEADER, *_rows(20, dt=1.0)]), ("mean time step", "[0.001, 0.1] s")
    if case == "first_rotation":
        return _csv(tmp_path, [HEADER, "0,0,0,0,0.1,0,0", *rows[1:]]), (
            "line 2", "first sample's rotation")
    if case == "non_utf8":
        path = tmp_path / "demo.csv"
        path.write_bytes(("\n".join([HEADER, *rows]) + "\n").encode() + b"0.5,\xff,0,0,0,0,0\n")
        return path, ("line 52", "not UTF-8")
    if case == "too_large":
        path = tmp_path / "demo.csv"
        with open(path, "wb") as f:
            f.truncate(3 * 2**20)
        return path, ("at most 2097152",)
    if case == "too_many_samples":
        return _csv(tmp_path, [HEADER, *_rows(20_001, dt=0.001, x=lambda i: 0.0)]), (
            "line 20002", "more than 20000 samples")
    raise KeyError(case)


DEMO_CASES = ["passwd", "not_csv_suffix", "directory", "passwd_as_csv", "empty",
              "wrong_header", "column_count", "not_a_number", "nan", "inf", "huge_value",
              "huge_rotation", "non_increasing_time", "too_few_samples", "one_nanosecond",
              "too_sparse", "first_rotation", "non_utf8", "too_large", "too_many_samples"]


@pytest.mark.parametrize("case", DEMO_CASES)
def test_bad_demonstration(tmp_path, capsys, case):
    demo, needles = _demo_case(tmp_path, case)
    path = _write(tmp_path, demonstration=str(demo))
    err = _assert_refused(capsys, ["run", path, "--out", tmp_path / "out"], "bad.yaml",
                          "demonstration", demo.name, *needles)
    # Nothing of the file is echoed (the first line of /etc/passwd starts "root:x:0:0").
    assert "root:" not in err and "abc" not in err


def test_a_demonstration_error_raised_later_is_still_exit_2(tmp_path, capsys, monkeypatch):
    """The CLI wraps the remaining input errors: a demo that breaks after validation (here,
    replaced between the check and the fit) is refused in one line, not a traceback."""
    import dct_drake.trial as trial
    from dct_drake.demos import load_demonstration as load

    bad = _csv(tmp_path, [HEADER, "0,0,0,0,0,0,0"])
    monkeypatch.setattr(trial, "simulate_trial", lambda *a, **k: load(bad))
    _assert_refused(capsys, ["run", _write(tmp_path), "--out", tmp_path / "out"], "demo.csv",
                    "line 2", "too few samples")


# --- Command-line flags. -------------------------------------------------------------------


def _flag_case(tmp_path, case):
    good = _write(tmp_path, filename="good.yaml")
    out = ["--out", tmp_path / "out"]
    if case == "seed_negative":
        return ["run", good, "--seed", "-1", *out], ("--seed", "[0, 2147483647]")
    if case == "seed_huge":
        return ["run", good, "--seed", str(2**63), *out], ("--seed", "[0, 2147483647]")
    if case == "seed_text":
        return ["run", good, "--seed", "abc", *out], ("--seed", "invalid int value")
    if case == "seed_many_digits":
        return ["run", good, "--seed", "9" * 100_000, *out], ("--seed", "invalid int value")
    if case == "method_unknown":
        return ["run", good, "--method", "nope", *out], ("--method", "'nope'", "pbvs")
    if case == "out_is_a_file":
        (tmp_path / "taken").write_text("keep me")
        return ["run", good, "--out", tmp_path / "taken"], ("--out", "taken", "not a folder")
    if case == "out_under_a_file":
        (tmp_path / "taken").write_text("keep me")
        return ["run", good, "--out", tmp_path / "taken" / "sub"], ("--out", "is a file")
    if case == "out_read_only":
        return ["run", good, "--out", "/proc/dct-drake-out"], ("--out", "not writable")
    if case == "out_holds_a_folder":
        (tmp_path / "out" / "metrics.json").mkdir(parents=True)
        return ["run", good, *out], ("--out", "metrics.json", "is a folder")
    if case == "html_is_a_folder":
        return ["run", good, *out, "--html", tmp_path], ("--html", "is a folder")
    if case == "html_read_only":
        return ["run", good, *out, "--html", "/proc/replay.html"], ("--html", "not writable")
    if case == "unknown_flag":
        return ["run", good, "--fast"], ("unrecognized arguments: --fast",)
    if case == "no_scenario":
        return ["run"], ("the following arguments are required: scenario",)
    if case == "unknown_command":
        return ["fly"], ("invalid choice: 'fly'",)
    if case == "record_out_not_csv":
        return ["record-demo", good, "--out", tmp_path / "demo.txt"], ("--out", ".csv file")
    if case == "record_duration_negative":
        return (["record-demo", good, "--out", tmp_path / "d.csv", "--duration", "-1"],
                ("--duration", "(0, 600] s"))
    if case == "record_duration_nan":
        return (["record-demo", good, "--out", tmp_path / "d.csv", "--duration", "nan"],
                ("--duration", "(0, 600] s"))
    if case == "record_no_source":
        return ["record-demo", "--out", tmp_path / "d.csv"], ("record-demo", "SCENARIO")
    if case == "record_both_sources":
        return (["record-demo", good, "--from-log", tmp_path / "log.npz", "--out",
                 tmp_path / "d.csv"], ("record-demo", "not both"))
    if case == "record_log_missing":
        return (["record-demo", "--from-log", tmp_path / "log.npz", "--out", tmp_path / "d.csv"],
                ("--from-log", "not found"))
    if case == "record_log_not_npz":
        return (["record-demo", "--from-log", good, "--out", tmp_path / "d.csv"],
                ("--from-log", ".npz file"))
    if case == "record_log_garbage":
        (tmp_path / "log.npz").write_bytes(b"not a zip archive")
        return (["record-demo", "--from-log", tmp_path / "log.npz", "--out", tmp_path / "d.csv"],
                ("--from-log", "not a readable .npz"))
    if case == "record_log_without_pose":
        np.savez(tmp_path / "log.npz", t=np.arange(5.0))
        return (["record-demo", "--from-log", tmp_path / "log.npz", "--out", tmp_path / "d.csv"],
                ("--from-log", "'X_WE'"))
    if case == "record_log_still":
        X = np.tile(np.concatenate([[0.4, 0, 0.3], np.eye(3).ravel()]), (50, 1))
        np.savez(tmp_path / "log.npz", t=np.arange(50) * 0.01, X_WE=X)
        return (["record-demo", "--from-log", tmp_path / "log.npz", "--out", tmp_path / "d.csv"],
                ("no motion",))
    if case == "demo_out_is_a_file":
        (tmp_path / "taken").write_text("keep me")
        return ["demo", "--out", tmp_path / "taken"], ("--out", "not a folder")
    raise KeyError(case)


FLAG_CASES = ["seed_negative", "seed_huge", "seed_text", "seed_many_digits", "method_unknown",
              "out_is_a_file", "out_under_a_file", "out_read_only", "out_holds_a_folder",
              "html_is_a_folder", "html_read_only", "unknown_flag", "no_scenario",
              "unknown_command", "demo_out_is_a_file", "record_out_not_csv",
              "record_duration_negative", "record_duration_nan", "record_no_source",
              "record_both_sources", "record_log_missing", "record_log_not_npz",
              "record_log_garbage", "record_log_without_pose", "record_log_still"]


@pytest.mark.parametrize("case", FLAG_CASES)
def test_bad_flag(tmp_path, capsys, case):
    argv, needles = _flag_case(tmp_path, case)
    _assert_refused(capsys, argv, *needles)
    if (tmp_path / "taken").exists():
        assert (tmp_path / "taken").read_text() == "keep me"


# --- verify and bench arguments. -----------------------------------------------------------

VERIFY_CASES = {
    "zeta_negative": (["--zeta", "-1"], "--zeta", "[0, 1] m"),
    "k_inf": (["--k", "inf"], "--k", "not finite"),
    "k_negative": (["--k", "-1"], "--k", "(0, 10000]"),
    "c_zero": (["--c", "0"], "--c", "(0, 1000]"),
    "m_nan": (["--m", "nan"], "--m", "not finite"),
    "eta_reversed": (["--eta-range", "3", "0.5"], "--eta-range", "LO <= HI"),
    "eta_zero": (["--eta-range", "0", "1"], "--eta-range", "[0.1, 10]"),
    "t0_huge": (["--t0", "1e9"], "--t0", "[0, 60] s"),
    "seed_negative": (["--seed", "-1"], "--seed", "[0, 2147483647]"),
    "goal_amplitude_negative": (["--goal-amplitude", "-1"], "--goal-amplitude", "[0, 1] m"),
    "never_settles": (["--c", "1e-6"], "--c", "at most 600 s"),
    "scenario_missing": (["--scenarios", "/nowhere/missing.yaml"], "--scenarios",
                         "missing.yaml: scenario file not found"),
    "solver_unknown": (["--solver", "mosek"], "--solver", "invalid choice"),
    "k_text": (["--k", "stiff"], "--k", "invalid float value"),
}


@pytest.mark.parametrize("case", sorted(VERIFY_CASES))
def test_bad_verify_argument(capsys, case):
    argv, flag, allowed = VERIFY_CASES[case]
    _assert_refused(capsys, ["verify", *argv], flag, allowed)


def test_verify_scenario_with_a_bad_field(tmp_path, capsys):
    path = _write(tmp_path, control_rate_hz="1e5")
    _assert_refused(capsys, ["verify", "--scenarios", path], "--scenarios", "bad.yaml",
                    "control_rate_hz", "[10, 1000] Hz")


def _bench_case(tmp_path, case):
    good = _write(tmp_path, filename="good.yaml")
    if case == "attempts_zero":
        return ["--scenarios", good, "--attempts", "0"], ("--attempts", "at least 1")
    if case == "attempts_huge":
        return ["--scenarios", good, "--attempts", "100000"], ("--attempts", "[1, 1000]")
    if case == "workers_negative":
        return ["--scenarios", good, "--workers", "-1"], ("--workers", "negative")
    if case == "duration_negative":
        return ["--scenarios", good, "--duration", "-1"], ("--duration", "positive")
    if case == "duration_inf":
        return ["--scenarios", good, "--duration", "inf"], ("good.yaml", "duration_s",
                                                            "not finite")
    if case == "methods_unknown":
        return ["--scenarios", good, "--methods", "dct,nope"], ("--methods", "'nope'")
    if case == "scenario_bad":
        return ["--scenarios", _write(tmp_path, seed="-1")], ("bad.yaml", "seed")
    if case == "out_is_a_file":
        (tmp_path / "taken").write_text("keep me")
        return ["--scenarios", good, "--out", tmp_path / "taken"], ("--out", "not a folder")
    if case == "suite_alias_bomb":
        bomb, last = _alias_bomb(9)
        suite = tmp_path / "suite.yaml"
        suite.write_text(bomb + f"name: s\nscenarios: *{last}\n")
        return ["--suite", suite], ("suite.yaml", "expanding aliases")
    if case == "suite_duplicate_key":
        suite = tmp_path / "suite.yaml"
        suite.write_text(f"name: s\nname: t\nscenarios: [{{file: {good}, category: mixed}}]\n")
        return ["--suite", suite], ("suite.yaml", "line 2", "duplicate key 'name'")
    raise KeyError(case)


BENCH_CASES = ["attempts_zero", "attempts_huge", "workers_negative", "duration_negative",
               "duration_inf", "methods_unknown", "scenario_bad", "out_is_a_file",
               "suite_alias_bomb", "suite_duplicate_key"]


@pytest.mark.parametrize("case", BENCH_CASES)
def test_bad_bench_argument(tmp_path, capsys, case):
    argv, needles = _bench_case(tmp_path, case)
    if "--out" not in argv:
        argv = [*argv, "--out", tmp_path / "bench"]
    _assert_refused(capsys, ["bench", *argv], *needles)


# --- The real console entry point, in a subprocess. ----------------------------------------


@pytest.mark.parametrize("case", ["alias_bomb", "non_utf8", "seed", "verify_k_inf"])
def test_subprocess_exits_2_with_one_line(tmp_path, case):
    if case in ("alias_bomb", "non_utf8"):
        path, needles = _raw_case(tmp_path, case)
        argv = ["run", str(path), "--out", str(tmp_path / "out")]
    elif case == "seed":
        argv = ["run", str(_write(tmp_path)), "--seed", "-1", "--out", str(tmp_path / "out")]
        needles = ("--seed",)
    else:
        argv = ["verify", "--k", "inf"]
        needles = ("--k", "not finite")
    result = subprocess.run([sys.executable, "-m", "dct_drake.cli", *argv],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 2, result.stderr
    assert "Traceback" not in result.stderr
    assert result.stderr.count("\n") == 1 and len(result.stderr) < MAX_STDERR
    assert result.stdout == ""
    for needle in needles:
        assert needle in result.stderr
    assert not (tmp_path / "out").exists()


# --- Good inputs still pass. ---------------------------------------------------------------

SUITES = sorted(p.name for p in SCENARIOS.glob("*_suite.yaml"))
SHIPPED_SCENARIOS = sorted(p.name for p in SCENARIOS.glob("*.yaml") if p.name not in SUITES)


@pytest.mark.parametrize("name", SHIPPED_SCENARIOS)
def test_shipped_scenarios_pass_validation(tmp_path, capsys, name):
    # The run gets past every check (the trial stand-in raises) and created its output folder.
    with pytest.raises(_Ran):
        main(["run", str(SCENARIOS / name), "--out", str(tmp_path / "out"), "--seed", "7"])
    assert (tmp_path / "out").is_dir()
    assert capsys.readouterr().err == ""


@pytest.mark.parametrize("name", sorted(p.name for p in (SCENARIOS / "demos").glob("*.csv")))
def test_shipped_demos_pass_validation(name):
    demo = load_demonstration(SCENARIOS / "demos" / name)
    assert len(demo) >= 10 and np.all(np.isfinite(demo.coordinates))


def test_the_paper_suite_passes_validation(tmp_path):
    from dct_drake.suite import load_suite
    from dct_drake.sweep.plan import resolve_scenarios

    suite = load_suite(SCENARIOS / "paper_suite.yaml")
    assert len(resolve_scenarios([(e.file, e.category) for e in suite.scenarios])) == 20


def test_default_verify_and_bench_arguments_pass_validation(tmp_path):
    with pytest.raises(_Ran):
        main(["verify"])
    with pytest.raises(_Ran):
        main(["bench", "--scenarios", str(_write(tmp_path, filename="good.yaml")), "--attempts",
              "1", "--out", str(tmp_path / "bench")])


def test_edges_of_the_ranges_are_accepted(tmp_path):
    """The documented ranges are closed where they say so: the bounds themselves load."""
    lower, upper, velocity = gen3_joint_limits()
    q = [6.28, float(upper[1]), -6.28, float(lower[3]), 0.0, float(upper[5]), 0.0]
    s = load_scenario(_write(
        tmp_path, control_rate_hz="1000", duration_s="0.01",  # 10 ticks
        robot=f"{{initial_q: {q}, max_joint_speed: {float(min(velocity))}}}",
        target=_target(pose="{translation: [0.6, 0.05, 0.03]}"),
        perception="{mode: ground_truth}",
    ))
    camera = load_scenario(_write(
        tmp_path, duration_s="1.0", control_rate_hz="10",
        perception="{frame_rate_hz: 120, noise: {dropout_rate: 0.9, outlier_rate: 0.5}, "
                   "latency_s: 0}",
    ))
    assert camera.perception.noise.dropout_rate == 0.9
    assert s.control_rate_hz == 1000.0 and s.robot.max_joint_speed == min(velocity)
    # A box resting exactly on the table top is clear of it.
    assert s.target.initial_pose.GetDeterministicValue().translation()[2] == 0.03


def test_the_ranges_table_documents_every_scenario_section():
    table = input_ranges_markdown()
    for field in ("control_rate_hz", "robot.max_joint_speed", "perception.frame_rate_hz",
                  "perception.latency_s", "perception.noise.dropout_rate", "robot.initial_q",
                  "target.motion", "demonstration CSV: t"):
        assert f"`{field}`" in table, field
    assert "1.2218" in table  # The velocity cap read from the URDF.


def test_error_is_a_value_error_with_one_short_line(tmp_path):
    long_path = "/nowhere/" + "/".join(["d" * 200] * 20) + ".csv"
    with pytest.raises(ScenarioError) as info:
        load_scenario(_write(tmp_path, demonstration=long_path))
    message = str(info.value)
    assert isinstance(info.value, ValueError)
    assert message.startswith(str(tmp_path / "bad.yaml") + ": demonstration: /nowhere/")
    assert "\n" not in message and len(message) <= validation.MAX_MESSAGE_CHARS


def test_the_ranges_script_prints_a_row_for_every_check():
    """scripts/input_ranges.py (the documentation's "Input ranges" tables) prints one row per
    checked row."""
    from dct_drake.verify_arguments import VERIFY_RANGES
    from dct_drake.demos import DEMO_RANGES
    from dct_drake.faults import FAULTS_RANGES
    from dct_drake.scenario import (
        FAULT_RANGES,
        OBSTACLE_RANGES,
        PERCEPTION_RANGES,
        SCENARIO_RANGES,
        SEGMENT_RANGES,
    )

    script = Path(__file__).resolve().parent.parent / "scripts" / "input_ranges.py"
    text = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                          check=True, timeout=120).stdout
    rows = [line for line in text.splitlines() if line.startswith("| `")]
    tables = [SCENARIO_RANGES, PERCEPTION_RANGES, FAULT_RANGES, OBSTACLE_RANGES, DEMO_RANGES,
              VERIFY_RANGES, FAULTS_RANGES, *SEGMENT_RANGES.values()]
    checks = sum(len(list(validation.leaf_rows(table))) for table in tables)
    # Written out in dct_drake.reference.flag_ranges_table: run --seed, --out, --html, bench
    # --attempts, --workers, --duration, --reference, --override, run --attempt, --split,
    # record-demo --duration, --out, --from-log.
    flags = 13
    assert len(rows) == checks + flags
    for row in rows:
        assert row.count(" | ") >= 2, row  # field | allowed | why


@pytest.mark.parametrize("argv, needle", [
    (["faults", "--attempts", "0"], "--attempts"),
    (["faults", "--duration", "-1"], "--duration"),
    (["faults", "--workers", "1000"], "--workers"),
    (["faults", "--methods", "nope"], "nope"),
    (["faults", "--scenario", "/nonexistent/x.yaml"], "x.yaml"),
])
def test_bad_faults_arguments_exit_2_before_any_trial(capsys, monkeypatch, argv, needle):
    import dct_drake.faults as faults

    def ran(*args, **kwargs):
        raise _Ran("validation let the input through")

    monkeypatch.setattr(faults, "run_faults", ran)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert needle in err and "Traceback" not in err and err.count("\n") == 1
