"""``annav-bench report``: the HTML flag, progress lines, the default run, help texts."""

import argparse
import json

import pytest

from benchmarks import cli


def _tiny_run(d):
    d.mkdir(parents=True)
    (d / "manifest.json").write_text(json.dumps({"config": {"agents": ["a"], "scenarios": ["s"]}}))
    lines = [
        json.dumps(
            {
                "agent": "a",
                "scenario": "s",
                "seed": k,
                "wall_time_s": 0.1,
                "steps": 1,
                "metrics": {"rms_pos_err_m": 0.1 + k},
            }
        )
        for k in range(2)
    ]
    (d / "episodes.jsonl").write_text("\n".join(lines) + "\n")
    return d


def test_report_html_flag_progress_and_default_run(tmp_path, capsys, monkeypatch):
    run = _tiny_run(tmp_path / "results" / "default")
    assert cli.main(["report", str(run), "--no-plots"]) == 0
    assert not (run / "report" / "report.html").exists()
    out = capsys.readouterr()
    assert "RMS position error" in out.out and "report: statistics of 2 episodes" in out.err
    monkeypatch.chdir(tmp_path)  # no argument: results/default
    assert cli.main(["report", "--html", "--no-plots", "--no-progress"]) == 0
    assert (run / "report" / "report.html").read_text().startswith("<!DOCTYPE html>")
    assert capsys.readouterr().err == ""


def _actions(parser: argparse.ArgumentParser):
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from ((name, a) for a in sub._actions)


def test_run_and_report_options_show_their_defaults(capsys):
    parser = cli.build_parser()
    for name in ("run", "report"):  # main's help formatter covers the others
        with pytest.raises(SystemExit):
            cli.main([name, "--help"])
        text = " ".join(capsys.readouterr().out.split())
        for sub_name, action in _actions(parser):
            if sub_name != name or action.default in (None, False, [], argparse.SUPPRESS):
                continue
            if "default" in (action.help or ""):
                continue
            assert f"(default: {action.default})" in text, (name, action.dest)
