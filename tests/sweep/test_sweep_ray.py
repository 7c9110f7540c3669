"""The same sweep on a local Ray instance (2 CPUs) gives the same table as the local pool, retries included."""

import csv
import json
import sys
from pathlib import Path

import pytest

# Ray is the optional extra coilbot[ray] (`make test` installs it); without it there is no Ray backend to test.
ray = pytest.importorskip("ray", reason="Ray Tune is the optional extra coilbot[ray]; pip install 'coilbot[ray]'")

from coilbot.cli.sweep import coilbot_group  # noqa: E402
from coilbot.errors import BadInput  # noqa: E402
from coilbot.sweep.ray_backend import connect  # noqa: E402
from coilbot.sweep.runner import run_sweep  # noqa: E402
from coilbot.sweep.spec import parse_spec  # noqa: E402

LAUNCHER = Path(__file__).with_name("sweep_launcher.py")
CLI = coilbot_group()


def spec(markers: Path):
    launcher = json.dumps([sys.executable, str(LAUNCHER), str(markers), "kill-first=1"])
    return parse_spec(f'command = "learn"\nseeds = [0, 1]\nretries = 2\ntimeout = 120\nlauncher = {launcher}\n'
                      '[fixed]\nalgo = "q-learning"\nboard = 4\nepisodes = 30\nepsilon = 0.2\n'
                      '[grid]\ncase = ["deterministic", "stochastic"]\n', cli=CLI)


def table(out: Path) -> tuple[list[str], list[list[str]]]:
    with open(out / "results.csv", newline="") as fh:
        header, *body = list(csv.reader(fh))
    keep = [i for i, c in enumerate(header) if not c.startswith("time.")]
    return [header[i] for i in keep], [[r[i] for i in keep] for r in body]


@pytest.fixture(scope="module")
def local_ray():
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield ray
    ray.shutdown()


def test_same_table_locally_and_on_ray(tmp_path, local_ray):
    local = run_sweep(spec(tmp_path / "m-local"), tmp_path / "local", max_parallel=2)
    on_ray = run_sweep(spec(tmp_path / "m-ray"), tmp_path / "ray", ray="auto")
    assert (local.backend, on_ray.backend) == ("local", "ray")
    assert local.ok == on_ray.ok == 4
    header, rows = table(tmp_path / "local")
    assert table(tmp_path / "ray") == (header, rows)
    assert "metric.total_steps" in header and "time.seconds" not in header
    # Seed 1 of each setting was killed part-way on its first attempt and retried, by the pool and by Tune.
    assert [r[header.index("attempts")] for r in rows] == ["1", "2", "1", "2"]
    for m in ("m-local", "m-ray"):
        assert len([p for p in (tmp_path / m).iterdir() if p.name.endswith("killed-while-running")]) == 2
    assert any(p.name.startswith("tune-") for p in (tmp_path / "ray" / "ray").iterdir())


def test_no_cluster_at_an_address_is_one_line(local_ray, monkeypatch):
    monkeypatch.setattr(local_ray, "is_initialized", lambda: False)

    def refuse(**kw):
        raise ConnectionError(f"Could not find any running Ray instance at {kw['address']}.\nmore")

    monkeypatch.setattr(local_ray, "init", refuse)
    with pytest.raises(BadInput, match=r"--ray 10\.0\.0\.1:6379: cannot join a Ray cluster \(Could not find") as err:
        connect(local_ray, "10.0.0.1:6379")
    assert "\n" not in str(err.value) and "ray start --head" in str(err.value)
