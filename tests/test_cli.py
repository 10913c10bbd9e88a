"""The irb120-adapt command line: sub-commands, JSON, degrees, errors."""

from __future__ import annotations

import json

import numpy as np
import pytest

from irb120_adapt.cli import main


def test_model_check_flags_link_4(capsys):
    assert main(["model", "--check"]) == 0
    out = capsys.readouterr().out
    assert "NON-PHYSICAL" in out and "1 non-physical link(s): joint_4" in out
    assert "Table 6.2 vs exact composite" in out


def test_model_check_json_and_degrees(capsys):
    assert main(["model", "--check", "--json", "--deg"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["non_physical_links"] == ["joint_4"]
    assert doc["angle_unit"] == "deg"
    np.testing.assert_allclose(doc["q_upper"], [165, 110, 70, 160, 120, 400])
    exact3 = [r for r in doc["payload_vs_table_6_2"] if r["case"] == "3kg"][0]["exact"]
    assert exact3[0] == pytest.approx(3.844)


def test_model_of_an_example_robot(capsys):
    assert main(["model", "--robot", "ur5", "--check"]) == 0
    assert "ur5: 6 joints" in capsys.readouterr().out


def test_unknown_robot_is_a_clean_error(capsys):
    assert main(["model", "--robot", "kuka"]) == 2
    err = capsys.readouterr().err
    assert "unknown robot 'kuka'" in err and "ur5" in err
