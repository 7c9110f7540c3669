"""Local sweeps: the table matches the learner run directly; kills are retried; --resume skips what succeeded."""

import csv
import json
import sys
from pathlib import Path

import pytest

from coilbot.cli import main
from coilbot.cli.sweep import coilbot_group
from coilbot.errors import BadInput
from coilbot.layout import Lattice
from coilbot.mdp.builders import paper_start, waypoint_mdp
from coilbot.sweep.runner import run_sweep
from coilbot.sweep.spec import parse_spec
from coilbot.tabular import paper_sarsa

LAUNCHER = Path(__file__).with_name("sweep_launcher.py")
CLI = coilbot_group()


def spec_text(seeds, *, launcher=None, retries=1, extra="") -> str:
    head = f"command = \"learn\"\nseeds = {list(seeds)}\nretries = {retries}\ntimeout = 120\n"
    if launcher is not None:
        head += f"launcher = {json.dumps([sys.executable, str(LAUNCHER), *launcher])}\n"
    return head + '[fixed]\nalgo = "paper-sarsa"\nboard = 4\nepisodes = 30\n' + extra


def rows(out: Path) -> list[dict]:
    with open(out / "results.csv", newline="") as fh:
        return list(csv.DictReader(fh))


def without_timing(out: Path, *, drop=()) -> list[dict]:
    return [{k: v for k, v in r.items() if not k.startswith("time.") and k not in drop} for r in rows(out)]


def attempts_run(markers: Path) -> list[str]:
    return sorted(p.name for p in markers.iterdir() if not p.name.endswith("killed-while-running"))


def test_table_matches_the_learner_run_directly(tmp_path, capsys):
    spec = tmp_path / "s.toml"
    spec.write_text(spec_text([0, 1], extra="[grid]\nstep-reward = [-5.0, -15.0]\n"))
    assert main(["sweep", str(spec), "--out", str(tmp_path / "out"), "--max-parallel", "2", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["trials"] == 4 and summary["ok"] == 4 and summary["failed"] == 0 and summary["backend"] == "local"
    table = rows(tmp_path / "out")
    assert [(r["param.step-reward"], r["seed"]) for r in table] == [("-5.0", "0"), ("-5.0", "1"), ("-15.0", "0"),
                                                                     ("-15.0", "1")]
    start = Lattice(4).waypoint_number(*paper_start(4))
    for step in (-5.0, -15.0):
        runs = paper_sarsa(waypoint_mdp(4, step_reward=step), episodes=30, seeds=[0, 1], start=start)
        for r in runs:
            row = next(x for x in table if float(x["param.step-reward"]) == step and int(x["seed"]) == r.seed)
            assert int(row["metric.total_steps"]) == r.total_steps
            assert float(row["metric.return_mean"]) == pytest.approx(r.returns.mean(), rel=1e-12)
            assert float(row["metric.return_last_10pct"]) == pytest.approx(r.returns[-3:].mean(), rel=1e-12)
            assert row["status"] == "ok" and row["attempts"] == "1"
    d = tmp_path / "out" / "trials" / table[0]["trial_id"]
    assert {p.name for p in d.iterdir()} >= {"params.json", "stdout.json", "stderr.log", "status.json",
                                             "attempt-1.json"}
    assert json.loads((d / "params.json").read_text())["argv"][:2] == ["coilbot", "learn"]
    assert (tmp_path / "out" / "results.parquet").is_file() == _has_pyarrow()
    # The same directory again, without --resume, is refused.
    assert main(["sweep", str(spec), "--out", str(tmp_path / "out")]) == 2
    assert "--resume" in capsys.readouterr().err


def _has_pyarrow() -> bool:
    try:
        import pyarrow  # noqa: F401
    except ImportError:
        return False
    return True


def test_a_killed_trial_is_retried(tmp_path):
    markers = tmp_path / "markers"
    plain = run_sweep(parse_spec(spec_text([0, 1]), cli=CLI), tmp_path / "plain")
    spec = parse_spec(spec_text([0, 1], launcher=[str(markers), "kill-first=0"]), cli=CLI)
    summary = run_sweep(spec, tmp_path / "killed")
    assert plain.ok == summary.ok == 2
    killed, other = spec.trials[0].id, spec.trials[1].id
    assert attempts_run(markers) == sorted([f"{killed}.1", f"{killed}.2", f"{other}.1"])
    assert (markers / f"{killed}.1.killed-while-running").is_file()
    first = json.loads((tmp_path / "killed" / "trials" / killed / "attempt-1.json").read_text())
    assert first["ok"] is False and first["returncode"] == -9 and first["reason"] == "killed by SIGKILL"
    table = rows(tmp_path / "killed")
    assert [r["attempts"] for r in table] == ["2", "1"]
    assert without_timing(tmp_path / "killed", drop=("attempts",)) == without_timing(tmp_path / "plain",
                                                                                      drop=("attempts",))


def test_without_retries_a_killed_trial_fails_and_a_refused_one_is_not_retried(tmp_path, capsys):
    spec = tmp_path / "s.toml"
    spec.write_text(spec_text([0, 1], retries=0, launcher=[str(tmp_path / "m"), "kill-first=1"]))
    assert main(["sweep", str(spec), "--out", str(tmp_path / "a")]) == 1
    table = rows(tmp_path / "a")
    assert [(r["status"], r["attempts"]) for r in table] == [("ok", "1"), ("failed", "1")]
    assert table[1]["metric.total_steps"] == ""
    refused = parse_spec(spec_text([0], retries=2).replace("episodes = 30", "episodes = 0"), cli=CLI)
    summary = run_sweep(refused, tmp_path / "b")
    st = json.loads((tmp_path / "b" / "trials" / refused.trials[0].id / "status.json").read_text())
    assert summary.failed == 1 and st["attempts"] == 1 and st["returncode"] == 2 and "episodes must be" in st["reason"]


def test_resume_skips_the_finished_trials(tmp_path, capsys):
    markers = tmp_path / "markers"
    out = tmp_path / "out"
    failing = spec_text([0, 1, 2, 3], retries=0, launcher=[str(markers), "fail=1,3"])
    half = run_sweep(parse_spec(failing, cli=CLI), out)
    assert (half.ok, half.failed) == (2, 2)
    assert len(attempts_run(markers)) == 4
    spec = tmp_path / "s.toml"
    spec.write_text(spec_text([0, 1, 2, 3], launcher=[str(markers), "pass"]))
    assert main(["sweep", str(spec), "--out", str(out), "--resume", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert (summary["skipped"], summary["ran"], summary["ok"]) == (2, 2, 4)
    ids = [t.id for t in parse_spec(spec.read_text(), cli=CLI).trials]
    assert attempts_run(markers) == sorted([f"{i}.1" for i in ids] + [f"{ids[1]}.2", f"{ids[3]}.2"])
    assert [r["attempts"] for r in rows(out)] == ["1", "2", "1", "2"]
    fresh = run_sweep(parse_spec(spec_text([0, 1, 2, 3]), cli=CLI), tmp_path / "fresh")
    assert fresh.ok == 4
    assert without_timing(out, drop=("attempts",)) == without_timing(tmp_path / "fresh", drop=("attempts",))


def test_ray_missing_says_how_to_install(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` now raises ImportError
    spec = tmp_path / "s.toml"
    spec.write_text(spec_text([0]))
    assert main(["sweep", str(spec), "--out", str(tmp_path / "out"), "--ray", "auto"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "pip install 'coilbot[ray]'" in err
    assert not (tmp_path / "out" / "trials").exists()


def test_cli_forms(tmp_path, capsys):
    assert main(["sweep", "report"]) == 2
    assert "sweep report DIR" in capsys.readouterr().err
    assert main(["sweep", "report", str(tmp_path), "--resume"]) == 2
    assert "takes no --resume" in capsys.readouterr().err
    assert main(["sweep", "report", str(tmp_path)]) == 2
    assert "no results.csv" in capsys.readouterr().err
    assert main(["sweep", "x.toml", "extra"]) == 2
    assert "unexpected argument 'extra'" in capsys.readouterr().err
    assert main(["sweep", "x.toml"]) == 2
    assert "needs --out" in capsys.readouterr().err
    with pytest.raises(BadInput, match="--max-parallel must be at least 1"):
        run_sweep(parse_spec(spec_text([0]), cli=CLI), tmp_path / "o", max_parallel=0)


def test_an_interrupted_sweep_kills_its_trials_and_keeps_the_table(tmp_path):
    spec = parse_spec(spec_text([0, 1, 2], launcher=[str(tmp_path / "m"), "slow=1,2"]), cli=CLI)

    def interrupt(job, att):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_sweep(spec, tmp_path / "out", max_parallel=2, on_done=interrupt)
    table = rows(tmp_path / "out")
    # Seed 0 finishes first and interrupts; slow seed 1 beside it is killed; seed 2 was cancelled, or
    # killed as it started.
    status = [r["status"] for r in table]
    assert status[:2] == ["ok", "failed"] and status[2] in ("failed", "not run")
    for r in table:
        if r["status"] == "failed":
            st = json.loads((tmp_path / "out" / "trials" / r["trial_id"] / "status.json").read_text())
            assert st["reason"] == "interrupted" and st["attempts"] == 1  # killed, and not retried
    assert 2 <= len(attempts_run(tmp_path / "m")) <= 3 - status.count("not run")  # seed 2 may die before its marker
    again = run_sweep(parse_spec(spec_text([0, 1, 2]), cli=CLI), tmp_path / "out", resume=True)
    assert (again.skipped, again.ok) == (1, 3)


def test_kill_unfinished_kills_a_left_over_trial(tmp_path):
    import socket
    import subprocess

    from coilbot.files import write_json
    from coilbot.sweep.trial import kill_unfinished

    proc = subprocess.Popen(["sleep", "60"], start_new_session=True)
    write_json(tmp_path / "attempt-1.json", {"attempt": 1, "ok": False, "host": socket.gethostname(), "pgid": 1})
    write_json(tmp_path / "attempt-2.json", {"attempt": 2, "host": socket.gethostname(), "pgid": proc.pid})
    assert kill_unfinished(tmp_path) and proc.wait(timeout=10) == -9
    write_json(tmp_path / "attempt-2.json", {"attempt": 2, "ok": True, "host": socket.gethostname(), "pgid": proc.pid})
    assert not kill_unfinished(tmp_path)  # finished attempts are left alone
