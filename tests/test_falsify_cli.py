"""``specmon falsify`` end to end on a tiny campaign: record, counterexamples, report, resume."""

import json
import subprocess
import sys


def falsify(*args):
    return subprocess.run([sys.executable, "-m", "specmon", "falsify", *map(str, args)], capture_output=True,
                          text=True, timeout=240)


def test_a_tiny_campaign_writes_its_record_counterexamples_and_report(tmp_path):
    out = tmp_path / "c"
    args = ["--param", "bias.y=0:15", "--param", "dh=-5:5", "--method", "corners", "--budget", "4",
            "--out", out, "--jobs", "1", "-q"]
    p = falsify(*args)
    assert p.returncode == 1, p.stderr  # bias.y = 15 m falsifies
    assert "falsifying runs: 2" in p.stdout and "causes: perception 2" in p.stdout
    runs = [json.loads(x) for x in (out / "runs.jsonl").read_text().splitlines()[1:]]
    assert [r["run"]["falsified"] for r in runs] == [False, False, True, True]
    assert sorted(f.name for f in (out / "counterexamples").glob("*.csv")) == ["cex-00002.csv", "cex-00003.csv"]
    html = (out / "report.html").read_text()
    assert "cause: perception" in html and "specmon sim --replay" in html and "counterfactual" in html


def test_list_names_the_bundled_campaigns():
    p = falsify("--list")
    assert p.returncode == 0 and "grid-truth" in p.stdout and "table2-truth" in p.stdout


def test_budgets_of_our_own_change_the_evidence_and_a_mistake_stops_before_any_run(tmp_path):
    args = ["--param", "bias.y=15,16", "--method", "grid", "--budget", "2", "--jobs", "1", "-q"]
    paper = falsify(*args, "--out", tmp_path / "paper")
    ours = falsify(*args, "--out", tmp_path / "ours", "--budgets", "y=20")
    assert paper.returncode == ours.returncode == 1, paper.stderr + ours.stderr
    assert "perception budgets: the paper's Table 2" in paper.stdout
    assert "perception budgets: y 20 m" in ours.stdout
    # 15 m of lateral bias is over the paper's 6.5 m budget, within a budget of 20 m
    assert "y: |error| up to 15" in (tmp_path / "paper" / "report.html").read_text()
    html = (tmp_path / "ours" / "report.html").read_text()
    assert "y: |error| up to 15" not in html and "every error within its budget" in html
    bad = falsify(*args, "--out", tmp_path / "bad", "--budgets", "y=two")
    assert bad.returncode == 2 and bad.stderr.strip().count("\n") == 0 and "'two' is not a number" in bad.stderr
    assert not (tmp_path / "bad").exists()
