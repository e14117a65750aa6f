"""``cdpr-bench instances``: each case's line holds every equilibrium of the oracle, and each one is checked
here against the geometry itself (cable lengths, rotation, energy), the line against its JSON schema, and
the robot's text against its hash."""

from __future__ import annotations

import json
import tomllib

import jsonschema
import numpy as np
import pytest

from benchmarks.cli import main
from benchmarks.formats.instances import SCHEMA, SCHEMA_FILE, InstanceFileError, certified_roots, read_instances
from problem.robot import robot_digest, robot_from_dict

QUICK = "benchmarks/suites/quick.csv"


@pytest.fixture(scope="module")
def instances(tmp_path_factory):
    """The instance lines of the quick suite's first three cases."""
    root = tmp_path_factory.mktemp("instances")
    lines = open(QUICK, encoding="utf-8").read().splitlines()
    suite = root / "three.csv"
    suite.write_text("\n".join(lines[:4]) + "\n")
    assert main(["instances", "--suite", str(suite), "--out", str(root / "out")]) == 0
    return root / "out", list(read_instances(root / "out"))


def _rotation(theta, phi, psi):
    """Rx(theta) Ry(phi) Rz(psi), written out."""
    c, s = np.cos, np.sin
    rx = np.array([[1, 0, 0], [0, c(theta), -s(theta)], [0, s(theta), c(theta)]])
    ry = np.array([[c(phi), 0, s(phi)], [0, 1, 0], [-s(phi), 0, c(phi)]])
    rz = np.array([[c(psi), -s(psi), 0], [s(psi), c(psi), 0], [0, 0, 1]])
    return rx @ ry @ rz


def test_every_line_follows_the_schema_written_beside_it(instances):
    folder, cases = instances
    assert json.loads((folder / SCHEMA_FILE).read_text()) == SCHEMA
    assert [case["case_id"] for case in cases] == ["paper", "paper-s2026-0000", "paper-s2026-0001"]
    for case in cases:
        jsonschema.validate(case, SCHEMA)


def test_the_robot_text_is_the_robot_of_its_hash(instances):
    _, cases = instances
    for case in cases:
        robot = robot_from_dict(tomllib.loads(case["robot"]["toml"]))
        assert robot_digest(robot) == case["robot"]["hash"]


def test_each_equilibrium_holds_its_cables_at_their_lengths_and_its_energy_and_rotation(instances):
    _, cases = instances
    for case in cases:
        robot = robot_from_dict(tomllib.loads(case["robot"]["toml"]))
        lengths = np.array(case["lengths"])
        for root in case["equilibria"]:
            rotation = _rotation(*root["euler"])
            np.testing.assert_allclose(root["rotation_matrix"], rotation, atol=1e-12)
            points = np.array(root["position"]) + robot.attachments @ rotation.T
            spans = np.linalg.norm(robot.anchors - points, axis=1)
            slack = np.array([i + 1 in root["slack_cables"] for i in range(len(lengths))])
            np.testing.assert_allclose(spans[~slack], lengths[~slack], atol=1e-7)
            assert np.all(spans[slack] <= lengths[slack] + 1e-7)
            assert np.all(np.array(root["tensions"])[slack] == 0)
            height = root["position"][2] + rotation[2] @ robot.center_of_gravity
            assert root["energy"] == pytest.approx(robot.mass * robot.gravity * height, rel=1e-9)


def test_the_generating_pose_is_one_labelled_root_and_the_count_is_certified(instances):
    folder, cases = instances
    for case in cases:
        generating = [root for root in case["equilibria"] if root["label"] == "generating"]
        assert len(generating) == 1
        pose = generating[0]["position"] + generating[0]["euler"]
        np.testing.assert_allclose(pose, case["truth"][:6], atol=1e-6)
        assert case["certificates"]["complete"]
        for subset in case["certificates"]["subsets"]:  # a degenerate subset (paper: cables 1, 3) has no isolated root
            assert subset["degenerate_system"] or subset["trace_test_passed"], subset["taut_cables"]
            assert subset["degenerate_system"] or subset["start_roots_verified"] == subset["paths_tracked"]
    readme = (folder / "README.md").read_text()
    assert f"{len(cases)} of the {len(cases)} cases have a count certified complete" in readme


def test_every_equilibrium_carries_an_interval_certificate_whose_box_fits_its_cable_lengths(instances):
    """The exact root lies within the certificate's radii of the stored pose, and the exact root holds its taut
    cables at their lengths exactly: so the stored pose misses them by at most what the radii allow (plus the
    rounding of the spans computed here)."""
    folder, cases = instances
    for case in cases:
        robot = robot_from_dict(tomllib.loads(case["robot"]["toml"]))
        lengths = np.array(case["lengths"])
        assert certified_roots(case) == len(case["equilibria"]) and case["certificates"]["roots_distinct"]
        assert case["certificates"]["roots_certified"] == len(case["equilibria"])
        for root in case["equilibria"]:
            certificate = root["certificate"]
            assert certificate["test"] == "krawczyk" and certificate["unique"] and not certificate["reason"]
            assert 0 < certificate["position_radius"] < 1e-9 and 0 < certificate["tension_radius"] < 1e-6
            rotation = np.array(root["rotation_matrix"])
            points = np.array(root["position"]) + robot.attachments @ rotation.T
            spans = np.linalg.norm(robot.anchors - points, axis=1)
            taut = np.array([i + 1 not in root["slack_cables"] for i in range(len(lengths))])
            allowed = (certificate["position_radius"] + 3 * np.max(np.abs(robot.attachments))
                       * certificate["rotation_radius"] + 1e-14 * np.max(lengths))
            assert np.all(np.abs(spans - lengths)[taut] <= allowed)
    count = sum(len(case["equilibria"]) for case in cases)
    assert f"{count} of the {count} equilibria carry an interval certificate" in (folder / "README.md").read_text()


def test_a_compressed_set_reads_back_as_the_plain_one(instances, tmp_path):
    folder, cases = instances
    suite = tmp_path / "one.csv"
    suite.write_text("\n".join(open(QUICK, encoding="utf-8").read().splitlines()[:2]) + "\n")
    assert main(["instances", "--suite", str(suite), "--out", str(tmp_path / "packed"), "--compress"]) == 0
    assert not (tmp_path / "packed" / "instances.jsonl").exists()
    (packed,) = read_instances(tmp_path / "packed")
    assert packed["case_id"] == cases[0]["case_id"] and len(packed["equilibria"]) == len(cases[0]["equilibria"])
    np.testing.assert_allclose(
        [root["position"] for root in packed["equilibria"]], [root["position"] for root in cases[0]["equilibria"]],
        atol=1e-9,
    )


def test_a_damaged_instance_file_is_refused_naming_its_line(tmp_path):
    path = tmp_path / "instances.jsonl"
    path.write_text('{"format": "cdpr-bench-instances-v1"}\n{not json\n')
    with pytest.raises(InstanceFileError, match="line 2"):
        list(read_instances(path))
    with pytest.raises(InstanceFileError, match="does not exist"):
        list(read_instances(tmp_path / "nowhere"))


def test_an_unknown_suite_is_one_line_and_exit_2(tmp_path, capsys):
    assert main(["instances", "--suite", "standrad", "--out", str(tmp_path / "out")]) == 2
    assert capsys.readouterr().err.count("\n") == 1 and not (tmp_path / "out").exists()


def test_the_readmes_summary_names_each_reason_once_with_its_cases_and_root_count():
    from benchmarks.commands.instances import certificate_summary

    def root(unique, reason="", radius=None):
        return {"certificate": {"unique": unique, "reason": reason,
                                "position_radius": radius, "tension_radius": radius}}

    records = [{"case_id": f"c{k}", "equilibria": [root(False, "pulleys"), root(False, "pulleys")]} for k in range(5)]
    records.append({"case_id": "d", "equilibria": [root(True, radius=1e-12), root(False, "singular")]})
    summary = certificate_summary(records)
    assert summary["certified"] == 1 and summary["roots"] == 12 and summary["position"] == 1e-12
    assert summary["uncertified"] == (" (not certified: 10 roots of c0, c1, c2 and 2 more: pulleys; "
                                      "1 roots of d: singular)")
