"""reproduce: tables, JSON, figures, determinism (on a short S-run via monkeypatched cycles)."""

from __future__ import annotations

import json

from irb120_adapt import report
from irb120_adapt.scenarios import run_scenario


def test_tables_and_atomic_json(tmp_path, irb120):
    runs = [run_scenario("S1", robot=irb120), run_scenario("S3", "3kg", robot=irb120, cycles=2)]
    txt = report.format_tables(runs)
    assert "thesis 'true' (T. 6.2)" in txt and "this run estimate" in txt and "S1 3kg" in txt
    assert txt == report.format_tables([run_scenario("S1", robot=irb120), runs[1]])  # deterministic
    report.write_json_atomic(tmp_path / "r.json", {"runs": [r.summary for r in runs],
                                                   "versions": report.package_versions()})
    doc = json.loads((tmp_path / "r.json").read_text())
    assert doc["versions"]["pin"] != "not installed"
    assert not list(tmp_path.glob("*.tmp"))


def test_reproduce_main_writes_everything(tmp_path, monkeypatch):
    import irb120_adapt.scenarios as sc

    orig = sc.run_scenario
    monkeypatch.setattr(sc, "run_scenario", lambda *a, **k: orig(*a, **{**k, "cycles": 2}))
    assert report.reproduce_main(["--out", str(tmp_path), "--quiet"]) == 0
    doc = json.loads((tmp_path / "results.json").read_text())
    assert len(doc["runs"]) == 6
    assert "fig_5_3_step_responses.png" in doc["figures"]
    for f in doc["figures"] + doc["playbacks"]:
        assert (tmp_path / f).stat().st_size > 1000
    from irb120_adapt.viz import load_result

    pb = load_result(tmp_path / "result_S3_3kg.npz")
    assert pb.q.shape == (len(pb.t), 6) and pb.q_ref.shape == pb.q.shape and pb.p_tool.shape == (len(pb.t), 3)
    assert (tmp_path / "playback_S1_3kg.html").read_text().lstrip().lower().startswith("<!doctype html")


def test_cli_reproduce_no_figures(tmp_path, monkeypatch, capsys):
    # The real entry point: irb120-adapt's reproduce sub-command (report.add_reproduce_arguments / run_reproduce).
    import irb120_adapt.scenarios as sc
    from irb120_adapt.cli import main

    orig = sc.run_scenario
    monkeypatch.setattr(sc, "run_scenario", lambda *a, **k: orig(*a, **{**k, "cycles": 2}))
    out = tmp_path / "repro"
    assert main(["reproduce", "--out", str(out), "--no-figures", "--quiet"]) == 0
    cap = capsys.readouterr()
    assert "Tables 6.2 / 6.3" in cap.out and cap.err == ""  # tables on stdout, no progress with --quiet
    doc = json.loads((out / "results.json").read_text())
    assert len(doc["runs"]) == 6 and doc["figures"] == []
    assert sorted(doc["playbacks"]) == sorted(p.name for p in out.iterdir() if p.suffix == ".npz")
    assert not list(out.glob("*.png")) and not list(out.glob("*.html"))


def test_cli_reproduce_help_lists_the_options(capsys):
    import pytest

    from irb120_adapt.cli import main

    with pytest.raises(SystemExit):
        main(["reproduce", "--help"])
    text = capsys.readouterr().out
    assert "--no-figures" in text and "--out" in text and "--quiet" in text
