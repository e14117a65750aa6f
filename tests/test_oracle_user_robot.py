"""A user's robot file through the oracle: start systems computed on first use, cached with their
digest, reused, recomputed when the cache file is damaged. The start systems of the paper robot
moved by a vector d are the paper's with X + d (same rotations, tensions and lengths), which
gives an exact, independent stand-in for the minutes of monodromy."""

import dataclasses
import json
from importlib import resources

import numpy as np
import pytest

from benchmarks.cli import main
from problem.equilibria import all_equilibria, regenerate, startdata
from problem.equilibria.monodromy import dehomogenise, homogenise, merge_roots, nonsingular_roots
from problem.equilibria.msolve import msolve_binary
from problem.equilibria.polynomial import quadratic_system
from problem.equilibria.tracker import track
from problem.robot import load_robot
from tests.paper_reference import PAPER_LENGTHS

SHIFT = np.array([1.0, -0.5, 2.0])

ROBOT = f"""
name = "moved-paper"
mass = 0.3
gravity = 9.8
center_of_gravity = [0.0, 0.0, 0.0]
anchors = {(np.array([[0.0, 3.0, 3.0], [3.0, 3.0, 3.0], [3.0, 0.0, 3.0], [0.0, 0.0, 3.0]]) + SHIFT).tolist()}
attachments = [[-0.15, 0.15, 0.0], [0.15, 0.15, 0.0], [0.15, -0.15, 0.0], [-0.15, -0.15, 0.0]]
[bounds]
position_min = {SHIFT.tolist()}
position_max = {(SHIFT + 3.0).tolist()}
angle_min = [-1.0472, -1.0472, -1.0472]
angle_max = [1.0472, 1.0472, 1.0472]
tension_min = 0.0
tension_max = 10.0
[sampling]
position_min = {(SHIFT + 0.4).tolist()}
position_max = {(SHIFT + 2.4).tolist()}
psi_min = -0.6
psi_max = 0.6
"""


@pytest.fixture
def moved(tmp_path, monkeypatch, paper):
    monkeypatch.setenv("CDPR_BENCH_CACHE", str(tmp_path / "cache"))
    computed = []

    def translated(robot, cables, **_):
        computed.append(cables)
        source = startdata.start_system(paper, cables)
        solutions = source.solutions.copy()
        solutions[:, :3] += SHIFT  # roots at h = 1: X moves with the anchors
        # the same roots moved: the trace verdict carries over
        return dataclasses.replace(source, system=quadratic_system(robot, cables), solutions=solutions), None

    monkeypatch.setattr(startdata, "compute_start_system", translated)
    path = tmp_path / "moved.toml"
    path.write_text(ROBOT)
    return path, computed


def _equilibria(path, capsys):
    command = ["equilibria", "--robot", str(path), "--lengths", *map(str, PAPER_LENGTHS), "--no-slack", "--json"]
    assert main(command) == 0
    return json.loads(capsys.readouterr().out)


def test_user_robot_start_systems_are_computed_cached_and_reused(moved, capsys, paper, tmp_path):
    path, computed = moved
    first = _equilibria(path, capsys)
    assert computed == [(0, 1, 2, 3)]
    expected = all_equilibria(paper, PAPER_LENGTHS, slack=False)
    assert first["complete"] and first["complex_count"] == expected.complex_count
    ours = np.array([s["position"] + s["tensions"] for s in first["solutions"]])
    truth = np.array([np.r_[s.position + SHIFT, s.tensions] for s in expected.solutions])
    assert len(ours) == len(truth) and np.all(np.min(np.abs(ours[:, None] - truth[None]).max(axis=2), axis=1) < 1e-8)
    (cached,) = (tmp_path / "cache" / "equilibria").glob("*.npz")
    assert cached.with_name(cached.name + ".sha256").is_file()
    assert oct(cached.parent.stat().st_mode & 0o777) == oct(0o700)
    startdata.forget_start_systems()
    assert _equilibria(path, capsys) == first and computed == [(0, 1, 2, 3)]  # read from the cache
    cached.write_bytes(cached.read_bytes()[:-4])  # truncated: its digest no longer matches
    startdata.forget_start_systems()
    assert _equilibria(path, capsys)["complex_count"] == first["complex_count"] and len(computed) == 2
    startdata.forget_start_systems()


def test_a_real_monodromy_run_is_cached_and_reused(tmp_path, monkeypatch):
    """No stand-in: a 2-cable subset of gantry3 moved by SHIFT (not shipped, so computed by
    monodromy, seconds),
    certified by the trace test, cached, then reused; its roots are gantry3's own (shipped) with
    X + SHIFT at the same squared lengths."""
    monkeypatch.setenv("CDPR_BENCH_CACHE", str(tmp_path / "cache"))
    gantry = load_robot("gantry3")
    robot = dataclasses.replace(gantry, name="moved-gantry3", anchors=gantry.anchors + SHIFT)
    startdata.forget_start_systems()
    assert startdata.ensure_start_systems(robot, [(0, 1)], progress=False) == [(0, 1)]
    assert len(list((tmp_path / "cache" / "equilibria").glob("*.npz.sha256"))) == 1
    startdata.forget_start_systems()
    assert startdata.ensure_start_systems(robot, [(0, 1)], progress=False) == []  # reused
    computed = startdata.start_system(robot, (0, 1))
    assert computed.trace_passed
    shipped = startdata.start_system(gantry, (0, 1))
    ends = track(shipped.system, homogenise(shipped.solutions), shipped.parameters, computed.parameters)
    truth = dehomogenise(ends.points)
    truth[:, :3] += SHIFT
    assert ends.success.all() and len(truth) == len(computed.solutions) == 40
    assert np.max(np.min(np.linalg.norm(truth[:, None] - computed.solutions[None], axis=2), axis=1)) < 1e-8
    startdata.forget_start_systems()


@pytest.mark.skipif(msolve_binary() is None, reason="msolve not installed (see problem/equilibria/msolve.py)")
def test_a_four_cable_spatial_robot_is_computed_by_deformation_and_certified(tmp_path, monkeypatch):
    """No stand-in, the case of a user's 4-cable robot with attachments off one plane: camera4
    moved by SHIFT, its all-taut start system carried from another robot's (seconds, where
    monodromy stalled minutes short) and certified complete; moved back by -SHIFT its 216 roots
    are distinct nonsingular roots of camera4's own equations, as many as msolve counts there."""
    monkeypatch.setenv("CDPR_BENCH_MSOLVE", str(msolve_binary()))  # found before its cache folder moves
    monkeypatch.setenv("CDPR_BENCH_CACHE", str(tmp_path / "cache"))
    camera = load_robot("camera4")
    robot = dataclasses.replace(camera, name="moved-camera4", anchors=camera.anchors + SHIFT)
    startdata.forget_start_systems()
    computed = startdata.start_system(robot, (0, 1, 2, 3))
    assert computed.trace_passed and computed.verified_count == len(computed.solutions) == 216
    back = computed.solutions.copy()
    back[:, :3] -= SHIFT
    own = quadratic_system(camera, (0, 1, 2, 3))
    assert len(nonsingular_roots(own, homogenise(back), np.ones(len(back), bool), computed.parameters)) == 216
    assert len(merge_roots(np.zeros((0, own.n_unknowns), complex), back)) == 216
    assert startdata.start_system(camera, (0, 1, 2, 3)).verified_count == 216
    startdata.forget_start_systems()


def _translated_cache(robot, source):
    """Cache ``source``'s shipped start systems moved by SHIFT as ``robot``'s (an exact stand-in:
    ``robot`` is ``source`` with its anchors moved by SHIFT)."""
    for cables in startdata.cable_subsets(robot):
        shipped = startdata.start_system(source, cables)
        solutions = shipped.solutions.copy()
        solutions[:, :3] += SHIFT
        moved = dataclasses.replace(shipped, system=quadratic_system(robot, cables), solutions=solutions)
        startdata.write_cached(robot, cables, moved, shipped.verified_count)


def test_regenerate_continue_on_a_robot_file_completes_a_cached_start_system(tmp_path, monkeypatch, capsys):
    """Issue 22: ``regenerate --continue FILE.toml`` answered "0 start system(s) computed; all
    cached" and did nothing for a cached start system short of roots. Here gantry3 moved by
    SHIFT has its start systems cached from gantry3's (moved), but cables {1, 2} with 4 of its
    40 roots dropped: --continue must find them again (the truth: gantry3's own roots moved)
    and say so, and --retrace must run the trace test on every subset."""
    monkeypatch.setenv("CDPR_BENCH_CACHE", str(tmp_path / "cache"))
    gantry = load_robot("gantry3")
    text = resources.files("problem").joinpath("robots/gantry3.toml").read_text()
    text = text.replace('name = "gantry3"', 'name = "moved-gantry3"').replace(
        "anchors = [[0.0, 0.0, 4.2], [6.0, 0.5, 4.0], [2.5, 4.0, 4.5]]",
        f"anchors = {(gantry.anchors + SHIFT).tolist()}")
    path = tmp_path / "moved-gantry3.toml"
    path.write_text(text)
    robot = load_robot(str(path))
    startdata.forget_start_systems()
    _translated_cache(robot, gantry)
    truth = startdata.start_system(robot, (0, 1))
    short = dataclasses.replace(truth, solutions=truth.solutions[4:], trace=float("nan"))
    startdata.write_cached(robot, (0, 1), short, 40)
    startdata.forget_start_systems()
    assert not startdata.start_system(robot, (0, 1)).trace_passed

    regenerate.main(["--continue", str(path)])
    said = capsys.readouterr().out
    assert "cables [1, 2] taut, continued: 40 roots" in said and "0 start system(s) not certified" in said
    startdata.forget_start_systems()
    done = startdata.start_system(robot, (0, 1))
    assert done.trace_passed and done.attempts == 1 and len(done.solutions) == 40
    gap = np.linalg.norm(truth.solutions[:, None] - done.solutions[None], axis=2)
    assert np.max(np.min(gap, axis=1)) < 1e-8  # every true root found, none twice (40 of 40)

    regenerate.main(["--retrace", str(path)])
    said = capsys.readouterr().out
    assert said.count("trace test run again") == len(startdata.cable_subsets(robot))
    startdata.forget_start_systems()
