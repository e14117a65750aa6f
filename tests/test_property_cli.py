"""Property: the command line, called in-process with generated arguments, ends with exit code
0 or 1, or with exit 2 and one line naming the problem (argparse's usage lines aside); never a
traceback, never a hang; a solve that prints ``converged: true`` prints a pose that solves the
equations; a refused ``run`` or ``poses`` creates nothing. A few checks run the real program."""

from __future__ import annotations

import contextlib
import io
import json
import math
import subprocess
import sys
import tempfile
from itertools import count
from pathlib import Path

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from benchmarks.cli import main
from methods.core.base import MAX_TOLERANCE
from methods.core.registry import available_methods
from problem import model
from problem.poses import PAPER_LENGTHS
from problem.robot import bundled_robot_names, load_robot
from tests.property_kit import bounded, examples, record

FOLDER = Path(tempfile.mkdtemp(prefix="cdpr-property-cli-"))
#: seconds a command may take here: solves run with --time-limit 5 (and small caps), plus start-up
RUN_BOUND = 20
(FOLDER / "a-file").write_text("x")
(FOLDER / "binary.toml").write_bytes(b"\x89PNG\r\n\x1a\n\x00\xff")
(FOLDER / "binary.csv").write_bytes(b"case_id,l1\n\xff\xfe\x00")
ROBOTS = {name: load_robot(name) for name in bundled_robot_names()}
_fresh = count()

numbers = st.one_of(
    st.floats(0.05, 8.0).map(repr),
    st.sampled_from(["nan", "inf", "-inf", "-1", "0", "1e400", "1e-320", "abc", "", "--json", "3"]),
)
integers = st.one_of(st.integers(-3, 4).map(str), st.sampled_from(["-1", "1e3", "x", "", "10" * 20, "2.5"]))
bad_robots = ["nosuch", str(FOLDER / "binary.toml"), str(FOLDER), "robot\x01"]
robots = st.sampled_from(bundled_robot_names() + bad_robots)


def mostly(good: st.SearchStrategy, bad: st.SearchStrategy) -> st.SearchStrategy:
    """``good`` nine times in ten, else ``bad``."""
    return st.integers(0, 9).flatmap(lambda k: bad if k == 0 else good)




def _out(kind: str) -> str:
    return {
        "new": str(FOLDER / f"out{next(_fresh)}"),
        "dev-full": "/dev/full",
        "below-file": str(FOLDER / "a-file" / "x"),
        "existing": str(FOLDER),
        "empty": "",
    }[kind]


OUT_KINDS = ["new", "new", "new", "dev-full", "below-file", "existing", "empty"]
#: case-file outputs: only a new one gets the .csv suffix (an empty --out must stay empty, not ".csv" here)
csv_outs = st.sampled_from(OUT_KINDS).map(lambda kind: _out(kind) + (".csv" if kind == "new" else ""))


@st.composite
def true_lengths(draw, robot_name: str) -> list[str]:
    robot = ROBOTS.get(robot_name, ROBOTS["paper"])
    t = np.array(draw(st.lists(st.floats(0.2, 0.8), min_size=6, max_size=6)))
    lo, hi = robot.sampling_position_min, robot.sampling_position_max
    pose = np.concatenate([lo + (hi - lo) * t[:3], (t[3:] - 0.5) * 0.4])
    return [repr(float(v)) for v in model.inverse_kinematics(robot, pose)]


@st.composite
def param_args(draw, method: str) -> list[str]:
    specs = available_methods()[method].params if method in available_methods() else {}
    args = []
    for key in draw(st.lists(st.sampled_from(sorted(specs) + ["nosuch"]), unique=True, max_size=3)):
        spec = specs.get(key)
        values = [str(spec.default), str(spec.low), str(spec.high), *map(str, spec.choices or ())] if spec else ["1"]
        args += ["--param", f"{key}={draw(mostly(st.sampled_from(values), numbers))}"]
    if draw(st.integers(0, 9)) == 0:
        args += ["--param", draw(st.sampled_from(["noequals", "=1", "a=b=c"]))]
    return args


@st.composite
def solve_argv(draw) -> list[str]:
    robot = draw(mostly(st.sampled_from(bundled_robot_names()), st.sampled_from(bad_robots)))
    method = draw(mostly(st.sampled_from(sorted(available_methods())), st.just("nosuch")))
    lengths = draw(mostly(true_lengths(robot), st.lists(numbers, min_size=1, max_size=7)))
    argv = ["solve", "--lengths", *lengths, "--method", method, "--robot", robot]
    argv += ["--max-iterations", draw(mostly(st.sampled_from(["0", "1", "3", "5"]), integers))]
    argv += ["--time-limit", draw(mostly(st.just("5"), numbers))]
    if draw(st.booleans()):
        argv += ["--seed", draw(mostly(st.integers(0, 2**32).map(str), integers))]
    argv += draw(param_args(method))
    return argv + ["--json"] if draw(st.booleans()) else argv


@st.composite
def poses_argv(draw) -> list[str]:
    argv = ["poses", "--count", draw(mostly(st.sampled_from(["0", "1"]), integers)),
            "--seed", draw(mostly(st.integers(0, 2**32).map(str), integers)),
            "--robot", draw(mostly(st.sampled_from(bundled_robot_names()), st.sampled_from(bad_robots))),
            "--out", draw(csv_outs)]
    if draw(st.booleans()):
        argv += ["--tension-margin", draw(mostly(st.sampled_from(["0", "0.05", "0.2"]), numbers))]
    return argv + (["--slack"] if draw(st.integers(0, 3)) == 0 else [])


@st.composite
def refused_run_argv(draw) -> list[str]:
    """``run`` with one argument bad: refused before any run starts, and before --out exists."""
    good = {"--suite": "quick", "--methods": "newton", "--repeats": "1", "--time-limit": "5", "--jobs": "1"}
    bad = {
        "--suite": ["nosuch", str(FOLDER / "binary.csv"), str(FOLDER / "missing.csv"), str(FOLDER)],
        "--methods": ["nosuch", ",", "newton,nosuch"],
        "--repeats": ["0", "-1", "1000000000000", "x"],
        "--time-limit": ["inf", "nan", "0", "-5", "x"],
        "--jobs": ["0", "-2", "x"],
    }
    flag = draw(st.sampled_from(sorted(bad)))
    args = dict(good, **{flag: draw(st.sampled_from(bad[flag]))})
    out = str(FOLDER / f"run{next(_fresh)}")
    return ["run", *[x for kv in args.items() for x in kv], "--no-progress", "--out", out]


junk_argv = st.lists(
    st.sampled_from(["solve", "poses", "run", "report", "methods", "equilibria", "study", "scaling", "--help",
                     "--lengths", "--method", "--robot", "--out", "--json", "--resume", "-x", "2.0", "nan", "", "--"]),
    max_size=6,
)


def _run_cli(argv: list[str]) -> tuple[int, str, str]:
    """Exit code, stdout and stderr of ``cdpr-bench argv`` run in this process."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err), bounded(RUN_BOUND):
        try:
            code = main(argv)
        except SystemExit as exc:  # argparse: --help (0) or a usage error (2)
            code = exc.code if isinstance(exc.code, int) else 2
    return code, out.getvalue(), err.getvalue()


def _check(argv: list[str], surface: str) -> tuple[int, str]:
    code, out, err = _run_cli(argv)
    assert "Traceback" not in err and "Traceback" not in out, err
    assert code in (0, 1, 2), (code, err)
    if code == 2:
        problem = [line for line in err.splitlines() if line and not line.startswith(("usage:", " "))]
        assert len(problem) == 1 and "error" in problem[0], err
    record(surface, "clean error" if code == 2 else "result")
    return code, out


@settings(max_examples=examples(250))
@given(solve_argv())
def test_solve_ends_cleanly_and_never_claims_a_wrong_pose(argv):
    code, out = _check(argv, "cli solve")
    if code == 0 and "--json" in argv:
        answer = json.loads(out)
        robot = ROBOTS.get(argv[argv.index("--robot") + 1])
        if answer["converged"] and robot is not None:
            lengths = np.array([float(v) for v in argv[argv.index("--lengths") + 1 : argv.index("--method")]])
            z = np.array(answer["position"] + answer["euler"] + answer["tensions"])
            r = model.residuals(robot, z, lengths)
            slack_aware = available_methods()[answer["method"]].slack_aware
            limit = math.sqrt(MAX_TOLERANCE)
            assert np.linalg.norm(r[robot.n_cables :]) <= limit
            assert np.all(r[: robot.n_cables] <= limit) if slack_aware else np.all(np.abs(r[: robot.n_cables]) <= limit)


@settings(max_examples=examples(120))
@given(poses_argv())
def test_poses_ends_cleanly_and_a_refusal_writes_nothing(argv):
    out = argv[argv.index("--out") + 1]
    existed = Path(out).exists()
    code, _ = _check(argv, "cli poses")
    if code == 2 and not existed:
        assert not Path(out).exists(), "a refused poses command wrote its output"


@settings(max_examples=examples(60))
@given(refused_run_argv())
def test_a_refused_run_ends_cleanly_and_creates_no_folder(argv):
    code, _ = _check(argv, "cli run")
    assert code == 2
    assert not Path(argv[-1]).exists(), f"run created --out before refusing: {argv}"


@settings(max_examples=examples(250))
@given(junk_argv)
def test_any_argument_list_ends_cleanly(argv):
    if argv[:1] in (["equilibria"], ["study"], ["scaling"], ["run"]) and "--help" not in argv:
        argv = [*argv, "--nosuchflag"]  # their valid forms run for seconds; their argument checks are under test
    _check(argv, "cli arguments")


def test_the_real_program_prints_one_line_and_exits_2_on_bad_input():
    for argv in (
        ["solve", "--lengths", "nan", "1", "1", "1"],
        ["solve", "--lengths", "1", "--robot", str(FOLDER / "binary.toml")],
        ["poses", "--count", "1", "--seed", "0", "--out", "/dev/full/x.csv"],
    ):
        command = [sys.executable, "-m", "benchmarks.cli", *argv]
        done = subprocess.run(command, capture_output=True, text=True, timeout=120)
        assert done.returncode == 2 and done.stderr.count("\n") == 1 and "error" in done.stderr, (argv, done.stderr)


def test_poses_slack_with_a_negative_seed_is_a_clean_error():
    argv = ["poses", "--count", "1", "--seed", "-1", "--robot", "paper", "--slack", "--out", str(FOLDER / "neg.csv")]
    with contextlib.redirect_stderr(io.StringIO()):
        assert main(argv) == 2


def test_poses_slack_refuses_a_nan_tension_margin():
    out = FOLDER / "slack-nan.csv"
    argv = ["poses", "--count", "1", "--seed", "0", "--slack", "--tension-margin", "nan", "--out", str(out)]
    with contextlib.redirect_stderr(io.StringIO()), contextlib.redirect_stdout(io.StringIO()):
        assert main(argv) == 2
    assert not out.exists()


def test_solve_with_a_negative_seed_is_a_clean_error():
    with contextlib.redirect_stderr(io.StringIO()), contextlib.redirect_stdout(io.StringIO()):
        assert main(["solve", "--lengths", *map(str, PAPER_LENGTHS), "--method", "scipy-lsq", "--seed", "-1"]) == 2
