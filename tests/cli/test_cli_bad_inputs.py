"""Bad input to every command: exit code 2, one line on stderr that names the fix, no traceback, no output.

One table per command (``transgrasp --help`` lists them): missing, truncated, wrong-format and
wrong-unit files; wrong shapes, dtypes, NaN/inf; empty masks; unwritable outputs; bad ``--set``
keys and values; out-of-range numbers. Each row is ``(id, argv, fix)``: ``argv`` may name files
of the ``files`` fixture as ``{f}/name`` and the output as ``{out}``; ``fix`` is a piece of the
message (what to do or what is wrong). Commands that train or run networks are checked only up to
their argument and input validation, which happens before any heavy work.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy.io import savemat

from transgrasp.cli import build_parser, main
from transgrasp.core import io as tio
from transgrasp.core.grasp import GraspGroup

H, W = 24, 32
K = np.array([[30.0, 0.0, 15.5], [0.0, 30.0, 11.5], [0.0, 0.0, 1.0]])
CONFIGS = Path(__file__).resolve().parents[2] / "configs"


# --------------------------------------------------------------------------------------------- inputs
@pytest.fixture(scope="module")
def files(tmp_path_factory) -> Path:
    """Tiny valid and broken inputs (32x24 images), written once for every table."""
    f = tmp_path_factory.mktemp("inputs")
    rng = np.random.default_rng(0)
    rgb = rng.integers(0, 255, (H, W, 3), np.uint8)
    depth_m = np.full((H, W), 0.7, np.float32)
    tio.write_rgb(f / "rgb.png", rgb)
    tio.write_rgb(f / "rgb.jpg", rgb)
    tio.write_depth_png(f / "depth.png", depth_m)
    tio.write_depth_exr(f / "depth.exr", depth_m)
    tio.cv2().imwrite(str(f / "depth_mm.exr"), depth_m * 1000)  # a float EXR holding millimetres
    tio.cv2().imwrite(str(f / "depth_nan.exr"), np.where(np.arange(W) < 5, np.nan, depth_m).astype(np.float32))
    np.save(f / "depth_neg.npy", -depth_m)
    np.save(f / "depth_3d.npy", np.stack([depth_m, depth_m]))
    np.save(f / "depth_str.npy", np.array(["0.7"] * 4))
    np.save(f / "depth_small.npy", depth_m[::2, ::2])
    for name in ("rgb.png", "depth.png", "depth.exr"):
        (f / f"trunc_{name}").write_bytes((f / name).read_bytes()[:60])
    (f / "garbage.mat").write_bytes(b"not a MATLAB file at all " * 4)
    (f / "binary.yaml").write_bytes(b"\xff\xfe\x00\x80 garbage")
    (f / "bad.yaml").write_text("fx: [1,\n")
    (f / "unknown.yaml").write_text("no_such_key: 1\n")
    cam = {"fx": 30.0, "fy": 30.0, "cx": 15.5, "cy": 11.5, "width": W, "height": H}
    (f / "cam.yaml").write_text(yaml.safe_dump(cam))
    (f / "cam_nokeys.yaml").write_text(yaml.safe_dump({"fx": 30.0, "width": W, "height": H}))
    (f / "cam_nan.yaml").write_text(yaml.safe_dump({**cam, "fx": float("nan")}))
    (f / "cam_str.yaml").write_text(yaml.safe_dump({**cam, "fx": "thirty"}))
    (f / "cam_aspect.yaml").write_text(yaml.safe_dump({**cam, "width": 64}))
    (f / "cam.txt").write_text("30 30 15.5 11.5")
    np.save(f / "K_2x2.npy", np.eye(2))
    savemat(f / "meta.mat", {"intrinsic_matrix": K, "factor_depth": np.array([[1000.0]])})
    savemat(f / "meta_nofactor.mat", {"intrinsic_matrix": K})
    savemat(f / "meta_strfactor.mat", {"intrinsic_matrix": K, "factor_depth": "abc"})
    ids = np.zeros((H, W), np.uint16)
    ids[6:18, 8:20] = 1
    tio.cv2().imwrite(str(f / "ids.png"), ids)
    tio.cv2().imwrite(str(f / "ids_empty.png"), np.zeros((H, W), np.uint16))
    tio.cv2().imwrite(str(f / "ids_small.png"), ids[::2, ::2])
    (f / "T_2x3.txt").write_text("1 0 0\n0 1 0\n")
    np.savetxt(f / "T_scaled.txt", np.diag([2.0, 2.0, 2.0, 2.0]))
    # camera 0.6 m above the table at x = 0.5 looking down; a grasp 0.52 m ahead of it (a plan that works)
    (f / "T.json").write_text(json.dumps({"matrix": [[-1, 0, 0, 0.5], [0, 1, 0, 0], [0, 0, -1, 0.6], [0, 0, 0, 1]]}))
    R = np.stack([[0, 0, 1.0], [1.0, 0, 0], [0, 1.0, 0]], axis=1)
    GraspGroup.from_poses(R[None], np.array([[0.0, 0.0, 0.52]]), widths_m=np.array([0.05])).save_npy(f / "g.npy")
    np.save(f / "g_5cols.npy", np.zeros((2, 5)))
    np.save(f / "g_nan.npy", np.full((1, 17), np.nan))
    np.save(f / "g_empty.npy", np.zeros((0, 17)))
    (f / "trunc_g.npy").write_bytes((f / "g.npy").read_bytes()[:70])
    header = "group,candidate,raw,radial,angle,centroid,anti,q,success\n"
    rows = "".join(f"g{i % 4},{i},{(i * 7 % 10) / 10},0.5,0.5,0.5,0.5,0.5,{i % 2}\n" for i in range(20))
    (f / "labels.csv").write_text(header + rows)
    (f / "labels_header.csv").write_text("a,b\n1,2\n")
    (f / "labels_text.csv").write_text(header + rows.replace("0.5", "half", 1))
    (f / "labels_success.csv").write_text(header + rows.replace(",1\n", ",7\n", 1))
    (f / "labels_few.csv").write_text(header + "".join(rows.splitlines(keepends=True)[:3]))
    (f / "labels_same.csv").write_text(header + rows.replace(",0\n", ",1\n"))
    (f / "labels.bin").write_bytes(b"\xff\xfe\x00\x80")
    (f / "labels_binary.csv").write_bytes(b"\xff\xfe\x00\x80 garbage")
    (f / "weights_binary.json").write_bytes(b"\xff\xfe\x00\x80")
    (f / "a_file").write_text("a file, not a folder")
    (f / "a_folder").mkdir()
    (f / "empty_dir").mkdir()
    return f


def _argv(template: list[str], files: Path, out: Path) -> list[str]:
    return [a.replace("{f}", str(files)).replace("{out}", str(out)) for a in template]


def _expect_clean_error(argv: list[str], fix: str, out: Path, capsys) -> None:
    """Exit 2 with one stderr line naming ``fix``, nothing under ``out``."""
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse: usage line + one error line
        code = exc.code
    captured = capsys.readouterr()
    lines = [ln for ln in captured.err.splitlines() if ln.strip()]
    assert code == 2, f"exit {code}; stderr: {captured.err}"
    assert "Traceback" not in captured.err
    assert lines and lines[-1].startswith("transgrasp") and ": error: " in lines[-1], captured.err
    message = lines[-1]
    assert len([ln for ln in lines if not ln.startswith("usage:") and not ln.startswith("  ")]) == 1, captured.err
    assert fix.lower() in message.lower(), f"{fix!r} not in {message!r}"
    left = [p for p in out.rglob("*") if p.is_file()] if out.is_dir() else ([out] if out.exists() else [])
    assert not left, f"left behind: {left}"


def _table(rows: list[tuple[str, list[str], str]]):
    return pytest.mark.parametrize(("argv", "fix"), [pytest.param(a, fx, id=i) for i, a, fx in rows])


FRAME = ["--rgb", "{f}/rgb.png", "--depth", "{f}/depth.png", "--intrinsics", "{f}/cam.yaml"]
QUICK = ["--masks", "{f}/ids.png", "--depth-source", "raw", "--no-report", "--out", "{out}"]


def _frame(**swap: str) -> list[str]:
    out = list(FRAME)
    for flag, value in swap.items():
        out[out.index("--" + flag) + 1] = value
    return out


# ------------------------------------------------------------------------------------------------ grasp
GRASP = [
    ("rgb-missing", [*_frame(rgb="{f}/nothere.png"), *QUICK], "not found"),
    ("rgb-truncated", [*_frame(rgb="{f}/trunc_rgb.png"), *QUICK], "cannot decode"),
    ("rgb-wrong-format", [*_frame(rgb="{f}/depth.exr"), *QUICK], "8-bit PNG/JPG"),
    ("depth-missing", [*_frame(depth="{f}/nothere.png"), *QUICK], "not found"),
    ("depth-truncated-png", [*_frame(depth="{f}/trunc_depth.png"), *QUICK], "cannot decode"),
    ("depth-truncated-exr", [*_frame(depth="{f}/trunc_depth.exr"), *QUICK], "cannot decode"),
    ("depth-8bit", [*_frame(depth="{f}/rgb.jpg"), *QUICK], "unknown depth format"),
    ("depth-colour-png", [*_frame(depth="{f}/rgb.png"), *QUICK], "single-channel 16-bit"),
    ("depth-mm-exr-as-metres", [*_frame(depth="{f}/depth_mm.exr"), *QUICK], "--depth-unit mm"),
    ("depth-mm-png-as-metres", [*FRAME, "--depth-unit", "m", *QUICK], "--depth-unit mm"),
    ("depth-scale-for-float", [*_frame(depth="{f}/depth.exr"), "--depth-scale", "1000", *QUICK], "--depth-unit"),
    ("depth-nan", [*_frame(depth="{f}/depth_nan.exr"), *QUICK], "--nan-as-missing"),
    ("depth-negative", [*_frame(depth="{f}/depth_neg.npy"), *QUICK], ">= 0"),
    ("depth-shape", [*_frame(depth="{f}/depth_3d.npy"), *QUICK], "(H, W)"),
    ("depth-dtype", [*_frame(depth="{f}/depth_str.npy"), *QUICK], "numeric"),
    ("depth-size", [*_frame(depth="{f}/depth_small.npy"), *QUICK], "register the depth"),
    ("depth-scale-zero", [*FRAME, "--depth-scale", "0", *QUICK], "positive number"),
    ("depth-scale-nan", [*FRAME, "--depth-scale", "nan", *QUICK], "positive number"),
    ("depth-unit-choice", [*FRAME, "--depth-unit", "inch", *QUICK], "invalid choice"),
    ("intrinsics-garbage-mat", [*_frame(intrinsics="{f}/garbage.mat"), *QUICK], "MATLAB v5/v7"),
    ("intrinsics-no-factor", [*_frame(intrinsics="{f}/meta_nofactor.mat"), *QUICK], "--depth-scale"),
    ("intrinsics-text-factor", [*_frame(intrinsics="{f}/meta_strfactor.mat"), *QUICK], "--depth-scale"),
    ("intrinsics-bad-yaml", [*_frame(intrinsics="{f}/bad.yaml"), *QUICK], "YAML"),
    ("intrinsics-binary", [*_frame(intrinsics="{f}/binary.yaml"), *QUICK], "YAML"),
    ("intrinsics-missing-keys", [*_frame(intrinsics="{f}/cam_nokeys.yaml"), *QUICK], "fx, fy, cx, cy"),
    ("intrinsics-nan", [*_frame(intrinsics="{f}/cam_nan.yaml"), *QUICK], "finite"),
    ("intrinsics-text-value", [*_frame(intrinsics="{f}/cam_str.yaml"), *QUICK], "number of pixels"),
    ("intrinsics-aspect", [*_frame(intrinsics="{f}/cam_aspect.yaml"), *QUICK], "aspect ratio"),
    ("intrinsics-format", [*_frame(intrinsics="{f}/cam.txt"), *QUICK], "use .yaml"),
    ("intrinsics-K-shape", [*_frame(intrinsics="{f}/K_2x2.npy"), *QUICK], "3x3"),
    ("masks-empty", [*FRAME, *QUICK, "--masks", "{f}/ids_empty.png"], "no instance"),
    ("masks-colour", [*FRAME, *QUICK, "--masks", "{f}/rgb.png"], "single-channel"),
    ("masks-size", [*FRAME, *QUICK, "--masks", "{f}/ids_small.png"], "the frame is 32x24"),
    ("masks-truncated", [*FRAME, *QUICK, "--masks", "{f}/trunc_rgb.png"], "cannot decode"),
    ("pose-shape", [*FRAME, *QUICK, "--T-base-cam", "{f}/T_2x3.txt"], "4x4"),
    ("pose-not-rigid", [*FRAME, *QUICK, "--T-base-cam", "{f}/T_scaled.txt"], "[0, 0, 0, 1]"),
    ("set-unknown-key", [*FRAME, *QUICK, "--set", "refine.gates.no_such=1"], "valid:"),
    ("set-not-a-number", [*FRAME, *QUICK, "--set", "refine.gates.max_tilt_deg=steep"], "expected a number"),
    ("set-nan", [*FRAME, *QUICK, "--set", "refine.gates.max_tilt_deg=.nan"], "finite number"),
    ("set-bad-yaml", [*FRAME, *QUICK, "--set", "refine.gates.max_tilt_deg=[1,"], "not valid YAML"),
    ("set-no-equals", [*FRAME, *QUICK, "--set", "refine.gates.max_tilt_deg"], "key.sub=value"),
    ("set-into-a-value", [*FRAME, *QUICK, "--set", "mask_erosion_px.x=1"], "not a config section"),
    ("set-bad-choice", [*FRAME, *QUICK, "--set", "refine.ideal=sideways"], "not one of"),
    ("config-missing", [*FRAME, *QUICK, "--config", "{f}/nothere.yaml"], "not found"),
    ("config-binary", [*FRAME, *QUICK, "--config", "{f}/binary.yaml"], "invalid YAML"),
    ("config-unknown-key", [*FRAME, *QUICK, "--config", "{f}/unknown.yaml"], "valid keys"),
    ("target-zero", [*FRAME, *QUICK, "--target", "0"], "1-based"),
    ("target-beyond-masks", [*FRAME, *QUICK, "--target", "5"], "holds 1 instance"),
    ("target-not-int", [*FRAME, *QUICK, "--target", "first"], "invalid int value"),
    ("out-under-a-file", [*FRAME, *QUICK, "--out", "{f}/a_file/run"], "is a file"),
    ("out-is-a-file", [*FRAME, *QUICK, "--out", "{f}/a_file"], "not a folder"),
    ("out-unwritable", [*FRAME, *QUICK, "--out", "/proc/transgrasp_out"], "writable"),
    ("realsense-and-files", ["--realsense", *FRAME, "--out", "{out}"], "not both"),
    ("depth-flag-missing", ["--rgb", "{f}/rgb.png", "--intrinsics", "{f}/cam.yaml", "--out", "{out}"], "--depth"),
    ("depth-weights-missing", [*FRAME, "--masks", "{f}/ids.png", "--depth-weights", "{f}/nothere", "--out", "{out}"],
     "not found"),
]


@_table(GRASP)
def test_grasp(argv, fix, files, tmp_path, capsys):
    out = tmp_path / "out"
    _expect_clean_error(["grasp", *_argv(argv, files, out)], fix, out, capsys)


# ------------------------------------------------------------------------------------------------- plan
PLAN_OK = ["--grasps", "{f}/g.npy", "--T-base-cam", "{f}/T.json", "--out", "{out}"]
PLAN = [
    ("grasps-missing", ["--grasps", "{f}/nothere.npy", "--out", "{out}"], "not found"),
    ("grasps-truncated", ["--grasps", "{f}/trunc_g.npy", "--out", "{out}"], "numpy.save"),
    ("grasps-shape", ["--grasps", "{f}/g_5cols.npy", "--out", "{out}"], "(N, 17)"),
    ("grasps-nan", ["--grasps", "{f}/g_nan.npy", "--out", "{out}"], "NaN"),
    ("grasps-empty", ["--grasps", "{f}/g_empty.npy", "--out", "{out}"], "holds 0 grasps"),
    ("index-out-of-range", [*PLAN_OK, "--index", "3"], "out of range"),
    ("dt-zero", [*PLAN_OK, "--dt", "0"], "--dt"),
    ("no-camera-pose", ["--grasps", "{f}/g.npy", "--out", "{out}"], "T_base_ee"),
    ("pose-shape", ["--grasps", "{f}/g.npy", "--T-base-cam", "{f}/T_2x3.txt", "--out", "{out}"], "4x4"),
    ("pose-binary", ["--grasps", "{f}/g.npy", "--T-base-cam", "{f}/weights_binary.json", "--out", "{out}"],
     "16 numbers"),
    ("vessel-unknown", [*PLAN_OK, "--vessel", "teapot", "--fill", "0.5"], "valid names"),
    ("fill-percent", [*PLAN_OK, "--vessel", "beaker_100ml", "--fill", "50"], "fraction"),
    ("fill-without-vessel", [*PLAN_OK, "--fill", "0.5"], "--fill needs --vessel"),
    ("set-unknown-key", [*PLAN_OK, "--set", "limits.warp=9"], "valid:"),
    ("set-negative-limit", [*PLAN_OK, "--set", "limits.max_acceleration_mps2=-1"], "> 0"),
    ("config-binary", [*PLAN_OK, "--config", "{f}/binary.yaml"], "invalid YAML"),
    ("out-is-a-file", ["--grasps", "{f}/g.npy", "--T-base-cam", "{f}/T.json", "--out", "{f}/a_file"], "not a folder"),
    ("out-unwritable", ["--grasps", "{f}/g.npy", "--T-base-cam", "{f}/T.json", "--out", "/proc/tg_plan"], "writable"),
]


@_table(PLAN)
def test_plan(argv, fix, files, tmp_path, capsys):
    out = tmp_path / "out"
    _expect_clean_error(["plan", *_argv(argv, files, out)], fix, out, capsys)


# -------------------------------------------------------------------------------------------- calibrate
CALIBRATE = [
    ("labels-missing", ["--labels", "{f}/nothere.csv", "--out", "{out}"], "not found"),
    ("labels-binary", ["--labels", "{f}/labels_binary.csv", "--out", "{out}"], "header must be"),
    ("labels-header", ["--labels", "{f}/labels_header.csv", "--out", "{out}"], "header must be"),
    ("labels-text-value", ["--labels", "{f}/labels_text.csv", "--out", "{out}"], "not a number"),
    ("labels-success-value", ["--labels", "{f}/labels_success.csv", "--out", "{out}"], "0/1"),
    ("labels-too-few", ["--labels", "{f}/labels_few.csv", "--out", "{out}"], "need at least"),
    ("labels-one-outcome", ["--labels", "{f}/labels_same.csv", "--out", "{out}"], "both outcomes"),
    ("heldout-range", ["--labels", "{f}/labels.csv", "--out", "{out}", "--heldout", "1.5"], "[0, 1)"),
    ("heldout-nan", ["--labels", "{f}/labels.csv", "--out", "{out}", "--heldout", "nan"], "[0, 1)"),
    ("method-choice", ["--labels", "{f}/labels.csv", "--out", "{out}", "--method", "magic"], "invalid choice"),
    ("out-is-a-folder", ["--labels", "{f}/labels.csv", "--out", "{f}/a_folder"], "give a file path"),
    ("out-folder-missing", ["--labels", "{f}/labels.csv", "--out", "{f}/no/such/w.json"], "does not exist"),
]


@_table(CALIBRATE)
def test_calibrate(argv, fix, files, tmp_path, capsys):
    out = tmp_path / "weights.json"
    _expect_clean_error(["calibrate", *_argv(argv, files, out)], fix, out, capsys)


# ------------------------------------------------------------------------------------------------ slosh
SLOSH = [
    ("vessel-unknown", ["--vessel", "teapot"], "valid names"),
    ("fill-percent", ["--fill", "50"], "not a percentage"),
    ("fill-nan", ["--fill", "nan"], "fraction"),
    ("distance-zero", ["--distance", "0"], "positive transport length"),
    ("velocity-zero", ["--velocity", "0"], "> 0"),
    ("accel-negative", ["--accel", "-1"], "> 0"),
    ("jerk-zero", ["--jerk", "0"], "> 0"),
    ("damping-range", ["--damping", "2"], "[0, 1)"),
    ("margin-negative", ["--margin", "-1"], ">= 0"),
    ("accel-not-a-number", ["--accel", "fast"], "invalid float value"),
    ("json-is-a-folder", ["--json", "{f}/a_folder"], "give a file path"),
    ("json-folder-missing", ["--json", "{f}/no/such/rows.json"], "does not exist"),
]


@_table(SLOSH)
def test_slosh(argv, fix, files, tmp_path, capsys):
    out = tmp_path / "rows.json"
    _expect_clean_error(["slosh", "--json", str(out), *_argv(argv, files, out)], fix, out, capsys)


# ---------------------------------------------------------------------------------------------- labware
LABWARE = [
    ("nothing-to-do", [], "pass --list"),
    ("fill-range", ["--render", "{out}", "--fill", "2"], "fraction"),
    ("fill-nan", ["--render", "{out}", "--fill", "nan"], "fraction"),
    ("render-format", ["--render", "{f}/labware.txt"], ".png"),
    ("render-folder-missing", ["--render", "{f}/no/such/labware.png"], "does not exist"),
    ("density-negative", ["--list", "--density", "-5"], "water = 1000"),
]


@_table(LABWARE)
def test_labware(argv, fix, files, tmp_path, capsys):
    out = tmp_path / "labware.png"
    _expect_clean_error(["labware", *_argv(argv, files, out)], fix, out, capsys)


# ------------------------------------------------------------------------------------------------- show
SHOW = [
    ("dataset-missing", ["{f}/nothere", "--out", "{out}"], "not found"),
    ("dataset-empty", ["{f}/empty_dir", "--out", "{out}"], "transgrasp synth"),
    ("dataset-is-a-file", ["{f}/a_file", "--out", "{out}"], "a_file"),
    ("sample-unknown", ["{data}", "--sample", "nope", "--out", "{out}"], "nope"),
    ("out-folder-missing", ["{data}", "--out", "{f}/no/such/montage.png"], "does not exist"),
    ("out-is-a-folder", ["{data}", "--out", "{f}/a_folder"], "give a file path"),
]


@_table(SHOW)
def test_show(argv, fix, files, dataset, tmp_path, capsys):
    out = tmp_path / "montage.png"
    _expect_clean_error(["show", *_argv(_with_data(argv, dataset), files, out)], fix, out, capsys)


# ------------------------------------------------------------------------------------------------ synth
SYNTH = [
    ("scenes-zero", ["--out", "{out}", "--scenes", "0"], "--scenes"),
    ("resolution-format", ["--out", "{out}", "--resolution", "640"], "WIDTHxHEIGHT"),
    ("resolution-zero", ["--out", "{out}", "--resolution", "0x0"], "at least 8"),
    ("spp-zero", ["--out", "{out}", "--spp", "0"], "--spp"),
    ("workers-zero", ["--out", "{out}", "--workers", "0"], "--workers"),
    ("shard-range", ["--out", "{out}", "--shard", "3/2"], "0 <= i < N"),
    ("set-unknown-key", ["--out", "{out}", "--set", "render.no_such=1"], "valid:"),
    ("set-negative-spp", ["--out", "{out}", "--set", "render.spp=-3"], "--spp"),
    ("set-bad-yaml", ["--out", "{out}", "--set", "render.spp={"], "not valid YAML"),
    ("config-binary", ["--out", "{out}", "--config", "{f}/binary.yaml"], "invalid YAML"),
    ("config-unknown-key", ["--out", "{out}", "--config", "{f}/unknown.yaml"], "valid keys"),
    ("out-is-a-file", ["--out", "{f}/a_file"], "not a folder"),
    ("out-required", [], "--out DIR is required"),
    ("merge-missing", ["--merge", "{f}/nothere"], "not a folder"),
    ("merge-empty", ["--merge", "{f}/empty_dir"], "no sample folders"),
]


@_table(SYNTH)
def test_synth(argv, fix, files, tmp_path, capsys):
    out = tmp_path / "data"
    _expect_clean_error(["synth", *_argv(argv, files, out)], fix, out, capsys)


# ------------------------------------------------------------------------------------------------ bench
BENCH = [
    ("frames-zero", ["--frames", "0"], "at least 1"),
    ("repeats-zero", ["--repeats", "0"], "at least 1"),
    ("threads-zero", ["--threads", "0"], "--threads"),
    ("data-missing", ["--data", "{f}/nothere"], "not found"),
    ("out-is-a-folder", ["--out", "{f}/a_folder"], "give a file path"),
    ("out-under-a-file", ["--out", "{f}/a_file/bench.json"], "not a folder"),
]


@_table(BENCH)
def test_bench(argv, fix, files, tmp_path, capsys):
    out = tmp_path / "bench.json"
    _expect_clean_error(["bench", "--out", str(out), *_argv(argv, files, out)], fix, out, capsys)


# ----------------------------------------------------------------------------------------------- trials
TRIALS = [
    ("trials-zero", ["--trials", "0"], ">= 1"),
    ("shard-range", ["--trials", "1", "--shard", "5/2"], "0 <= i < N"),
    ("config-missing", ["--config", "{f}/nothere.yaml"], "configs/sim_"),
    ("config-binary", ["--config", "{f}/binary.yaml"], "invalid YAML"),
    ("config-unknown-key", ["--config", "{f}/unknown.yaml"], "valid keys"),
    ("set-unknown-key", ["--set", "trial.no_such=1"], "valid:"),
    ("set-text-for-number", ["--set", "trial.grip_force_n=strong"], "expected a number"),
    ("label-candidates-negative", ["--label-candidates", "-1"], ">= 0"),
    ("liquid-fill", ["--liquid", "--fill", "2"], "[0, 1]"),
    ("liquid-accel", ["--liquid", "--accel", "-1"], "positive"),
    ("liquid-velocity", ["--liquid", "--velocity", "0"], "positive"),
    ("out-is-a-file", ["--out", "{f}/a_file"], "not a folder"),
    ("out-unwritable", ["--out", "/proc/tg_trials"], "writable"),
    ("completion-weights-missing", ["--depth", "completed", "--completion-weights", "{f}/nothere"], "not found"),
    ("masks-network-completed-depth", ["--masks", "network", "--depth", "completed"], "--depth raw or gt"),
    ("masks-network-liquid", ["--masks", "network", "--liquid"], "not --liquid"),
    ("masks-unknown", ["--masks", "oracle"], "invalid choice"),
]


@_table(TRIALS)
def test_trials(argv, fix, files, tmp_path, capsys):
    out = tmp_path / "trials"
    _expect_clean_error(["trials", "--out", str(out), *_argv(argv, files, out)], fix, out, capsys)


# ------------------------------------------------------------------------------------------------- demo
DEMO = [
    ("out-is-a-file", ["--out", "{f}/a_file"], "not a folder"),
    ("out-under-a-file", ["--out", "{f}/a_file/demo"], "is a file"),
    ("out-unwritable", ["--out", "/proc/tg_demo"], "writable"),
]


@_table(DEMO)
def test_demo(argv, fix, files, tmp_path, capsys):
    _expect_clean_error(["demo", *_argv(argv, files, tmp_path)], fix, tmp_path / "nothing", capsys)


# ------------------------------------------------------------------------------------------- eval, train
@pytest.fixture(scope="module")
def dataset(tmp_path_factory) -> Path:
    """Two tiny samples in our synthetic format, with annotations."""
    from transgrasp.datasets.synthetic import build_coco, list_samples, write_annotations, write_sample

    root = tmp_path_factory.mktemp("dataset")
    rng = np.random.default_rng(1)
    ids = np.zeros((H, W), np.uint16)
    ids[6:18, 8:20] = 1
    for i in range(2):
        depth = np.full((H, W), 0.7, np.float32)
        write_sample(
            root, f"{i:06d}", rgb=rng.integers(0, 255, (H, W, 3), np.uint8), depth_raw_m=depth, depth_gt_m=depth,
            normals_gt=np.full((H, W, 3), np.nan, np.float32), instance_ids=ids,
            meta={"intrinsics": {"fx": 30.0, "fy": 30.0, "cx": 15.5, "cy": 11.5, "width": W, "height": H},
                  "objects": [{"id": 1, "type": "beaker", "transparent": True}]},
        )
    write_annotations(root, build_coco(root, list_samples(root)))
    return root


def _with_data(argv: list[str], dataset: Path) -> list[str]:
    return [a.replace("{data}", str(dataset)) for a in argv]


EVAL_DET = [
    ("data-missing", ["--data", "{f}/nothere", "--out", "{out}"], "not found"),
    ("data-unknown-layout", ["--data", "{f}/empty_dir", "--out", "{out}"], "give kind="),
    ("max-images-negative", ["--data", "{data}", "--out", "{out}", "--max-images", "-1"], ">= 0"),
    ("weights-missing", ["--data", "{data}", "--out", "{out}", "--weights", "{f}/nothere"], "not found"),
    ("out-is-a-folder", ["--data", "{data}", "--out", "{f}/a_folder"], "give a file path"),
    ("out-folder-missing", ["--data", "{data}", "--out", "{f}/no/such/det.json"], "does not exist"),
]
EVAL_DEPTH = [
    ("data-missing", ["--data", "{f}/nothere", "--out", "{out}"], "not found"),
    ("limit-negative", ["--data", "{data}", "--out", "{out}", "--limit", "-1"], ">= 0"),
    ("val-fraction-range", ["--data", "{data}", "--out", "{out}", "--split", "val", "--val-fraction", "2"], "[0, 1]"),
    ("weights-missing", ["--data", "{data}", "--out", "{out}", "--weights", "{f}/nothere"], "not found"),
    ("classical-choice", ["--data", "{data}", "--out", "{out}", "--classical", "magic"], "invalid choice"),
    ("out-is-a-folder", ["--data", "{data}", "--out", "{f}/a_folder"], "give a file path"),
]
EVAL_GRASP = [
    ("data-missing", ["--data", "{f}/nothere", "--out", "{out}"], "not found"),
    ("limit-negative", ["--data", "{data}", "--out", "{out}", "--limit", "-1"], ">= 0"),
    ("config-missing", ["--data", "{data}", "--out", "{out}", "--config", "{f}/nothere.yaml"], "not found"),
    ("config-binary", ["--data", "{data}", "--out", "{out}", "--config", "{f}/binary.yaml"], "invalid YAML"),
    ("weights-missing", ["--data", "{data}", "--out", "{out}", "--weights", "{f}/nothere.json"], "not found"),
    ("weights-binary", ["--data", "{data}", "--out", "{out}", "--weights", "{f}/weights_binary.json"], "JSON"),
    ("depth-weights-missing", ["--data", "{data}", "--out", "{out}", "--depth", "completed", "--depth-weights",
                               "{f}/nothere"], "not found"),
    ("out-is-a-folder", ["--data", "{data}", "--out", "{f}/a_folder"], "give a file path"),
]
EVAL_REAL = [
    ("data-missing", ["--data", "{f}/nothere", "--out", "{out}"], "not found"),
    ("limit-negative", ["--data", "{data}", "--out", "{out}", "--limit", "-1"], ">= 0"),
    ("masks-choice", ["--data", "{data}", "--out", "{out}", "--masks", "guess"], "invalid choice"),
]


@pytest.mark.parametrize(
    ("stage", "argv", "fix"),
    [pytest.param(s, a, fx, id=f"{s}-{i}") for s, table in
     (("det", EVAL_DET), ("depth", EVAL_DEPTH), ("grasp", EVAL_GRASP), ("real", EVAL_REAL)) for i, a, fx in table],
)
def test_eval(stage, argv, fix, files, dataset, tmp_path, capsys):
    out = tmp_path / "eval.json"
    _expect_clean_error(["eval", stage, *_argv(_with_data(argv, dataset), files, out)], fix, out, capsys)


TRAIN_DET = [
    ("config-required", ["--data", "{data}", "--out", "{out}"], "give --config"),
    ("config-missing", ["--config", "{f}/nothere.yaml", "--data", "{data}", "--out", "{out}"], "not found"),
    ("config-binary", ["--config", "{f}/binary.yaml", "--data", "{data}", "--out", "{out}"], "invalid YAML"),
    ("config-unknown-key", ["--config", "{f}/unknown.yaml", "--data", "{data}", "--out", "{out}"], "valid keys"),
    ("set-unknown-key", ["--config", str(CONFIGS / "det_lite.yaml"), "--data", "{data}", "--out", "{out}",
                         "--set", "train.no_such=1"], "valid:"),
    ("set-text-for-number", ["--config", str(CONFIGS / "det_lite.yaml"), "--data", "{data}", "--out", "{out}",
                             "--set", "train.max_steps=many"], "expected an integer"),
    ("data-missing", ["--config", str(CONFIGS / "det_lite.yaml"), "--data", "{f}/nothere", "--out", "{out}"],
     "not found"),
    ("out-is-a-file", ["--config", str(CONFIGS / "det_lite.yaml"), "--data", "{data}", "--out", "{f}/a_file"],
     "not a folder"),
]
TRAIN_DEPTH = [
    ("config-missing", ["--config", "{f}/nothere.yaml", "--data", "{data}", "--out", "{out}"], "not found"),
    ("config-binary", ["--config", "{f}/binary.yaml", "--data", "{data}", "--out", "{out}"], "invalid YAML"),
    ("set-unknown-key", ["--config", str(CONFIGS / "depth_lite.yaml"), "--data", "{data}", "--out", "{out}",
                         "--set", "train.no_such=1"], "valid:"),
    ("set-bad-yaml", ["--config", str(CONFIGS / "depth_lite.yaml"), "--data", "{data}", "--out", "{out}",
                      "--set", "train.max_steps=[1,"], "not valid YAML"),
    ("data-missing", ["--config", str(CONFIGS / "depth_lite.yaml"), "--data", "{f}/nothere", "--out", "{out}"],
     "not found"),
    ("out-under-a-file", ["--config", str(CONFIGS / "depth_lite.yaml"), "--data", "{data}", "--out",
                          "{f}/a_file/run"], "is a file"),
]


@pytest.mark.parametrize(
    ("stage", "argv", "fix"),
    [pytest.param(s, a, fx, id=f"{s}-{i}") for s, table in (("det", TRAIN_DET), ("depth", TRAIN_DEPTH))
     for i, a, fx in table],
)
def test_train(stage, argv, fix, files, dataset, tmp_path, capsys):
    out = tmp_path / "run"
    _expect_clean_error(["train", stage, *_argv(_with_data(argv, dataset), files, out)], fix, out, capsys)


# -------------------------------------------------------------------------------------------- coverage
TABLES = {
    "grasp": GRASP, "plan": PLAN, "calibrate": CALIBRATE, "slosh": SLOSH, "labware": LABWARE, "show": SHOW,
    "synth": SYNTH, "bench": BENCH, "trials": TRIALS, "demo": DEMO,
    "eval det": EVAL_DET, "eval depth": EVAL_DEPTH, "eval grasp": EVAL_GRASP, "eval real": EVAL_REAL,
    "train det": TRAIN_DET, "train depth": TRAIN_DEPTH,
}


def _commands() -> list[str]:
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    names = []
    for name, p in sub.choices.items():
        stages = [a for a in p._actions if a.dest == f"{name}_command"]
        names += [f"{name} {s}" for s in stages[0].choices] if stages else [name]
    return names


def test_every_command_has_a_bad_input_table():
    missing = sorted(set(_commands()) - set(TABLES))
    assert not missing, f"add a table of bad inputs for: {missing}"


# ------------------------------------------------------------------------------------ regressions
def test_mm_exr_with_depth_unit_mm_is_read(files, tmp_path):
    """Regression: the millimetre EXR was checked before --depth-unit mm was applied, and refused asking for it."""
    depth = tio.read_depth(files / "depth_mm.exr", depth_unit="mm")
    np.testing.assert_allclose(depth, 0.7, atol=1e-6)
    out = tmp_path / "out"
    assert main(["grasp", *_argv(_frame(depth="{f}/depth_mm.exr"), files, out), "--depth-unit", "mm",
                 *_argv(QUICK, files, out)]) == 0
    assert (out / "result.json").is_file()


def test_unexpected_error_is_one_line_and_exit_1(monkeypatch, capsys):
    """A bug (not a TransGraspError) still ends in one line that says to report it, exit code 1."""
    import transgrasp.commands.labware as labware

    def broken(rows_density):  # stands in for a bug deep in a command
        raise ZeroDivisionError("float division by zero")

    monkeypatch.delenv("TRANSGRASP_TRACEBACK", raising=False)
    monkeypatch.setattr(labware, "catalogue_rows", broken)
    assert main(["labware", "--list"]) == 1
    err = capsys.readouterr().err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert "internal error: ZeroDivisionError" in err and "report" in err
    monkeypatch.setenv("TRANSGRASP_TRACEBACK", "1")
    with pytest.raises(ZeroDivisionError):
        main(["labware", "--list"])


def test_real_process_exits_2_without_traceback(files, tmp_path):
    """The installed entry point, in its own process: the garbage meta.mat of the issue."""
    out = tmp_path / "out"
    env = {k: v for k, v in os.environ.items() if k != "TRANSGRASP_TRACEBACK"}
    proc = subprocess.run(
        [sys.executable, "-m", "transgrasp", "grasp", *_argv(_frame(intrinsics="{f}/garbage.mat"), files, out),
         "--out", str(out)],
        capture_output=True, text=True, timeout=120, env=env,
    )
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    assert proc.stderr.strip().splitlines()[-1].startswith("transgrasp grasp: error: ")
    assert "MATLAB" in proc.stderr and not out.exists()
