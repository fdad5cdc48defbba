"""Interrupted and concurrent streamed sweeps, with real processes: SIGTERM and SIGINT are reported in one line
and leave the finished chunks; SIGKILL leaves them too; ``--resume`` goes on from them to the same file, byte
for byte, as an uninterrupted run; another config, grid or a running sweep is refused.

The kill moments are drawn from a seeded generator (the suite is deterministic); ``DEG_FUZZ=N`` kills N times.
"""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pyarrow")

ROOT = Path(__file__).resolve().parents[1]
#: 3 chunks of 16384 designs: about a second
GRID = ["lambda_m=1.5..5:240", "phi_in=0.5 kV..6 kV:200"]
KILLS = max(1, int(os.environ.get("DEG_FUZZ", "0") or 0) // 50)  # DEG_FUZZ=N: N/50 kills per signal


def deg(*args, cwd):
    return subprocess.run([sys.executable, "-m", "degcli", *args], cwd=cwd, capture_output=True, text=True,
                          timeout=300)


#: ``deg`` with each chunk taking a second longer: a sweep still running when a test signals it, however fast
#: the machine (a test that needs the signal to land mid-sweep would otherwise depend on the timing)
SLOW_DEG = """
import sys, time
from degcli import sweeps
computed = sweeps.run_chunk
def run_chunk(*args, **kwargs):
    cols = computed(*args, **kwargs)
    time.sleep(1.0)
    return cols
sweeps.run_chunk = run_chunk
sys.argv[0] = "deg"
from degcli.cli.main import main
main()
"""


def start(*args, cwd, slow=False):
    command = [sys.executable, "-c", SLOW_DEG] if slow else [sys.executable, "-m", "degcli"]
    return subprocess.Popen([*command, *args], cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def sweep_args(out, *extra):
    return ["sweep", *GRID, "--out-data", out, "--no-plot", *extra]


def hidden(folder: Path):
    return sorted(p.name for p in folder.iterdir() if p.name.startswith("."))


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    folder = tmp_path_factory.mktemp("reference")
    res = deg(*sweep_args("ref.parquet"), cwd=folder)
    assert res.returncode == 0, res.stderr
    return (folder / "ref.parquet").read_bytes()


def interrupt(folder, out, sig, delay_s, *extra, until="_resume.json", slow=False):
    """Start a sweep, wait until it is writing (its work folder has its record; ``until="part-*.arrow"``: a chunk is
    finished in it), then ``delay_s`` more, and signal it (slow: a sweep whose chunks take a second longer)."""
    proc = start(*sweep_args(out, *extra), cwd=folder, slow=slow)
    work = folder / f".{out}.partial"
    t0 = time.monotonic()
    while not (work.exists() and list(work.glob(until))) and proc.poll() is None and time.monotonic() - t0 < 60:
        time.sleep(0.01)
    time.sleep(delay_s)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    return proc.returncode, err


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL])
def test_a_sweep_killed_at_random_moments_resumes_to_the_same_file(tmp_path, reference, sig):
    rng = np.random.default_rng(int(sig))
    for trial, delay_s in enumerate(rng.uniform(0.0, 0.8, KILLS)):
        out = f"big{trial}.parquet"
        code, err = interrupt(tmp_path, out, sig, delay_s)
        work = tmp_path / f".{out}.partial"
        # -SIGTERM: the signal came as the interpreter was exiting, after the file was complete
        assert code in (0, -signal.SIGTERM, 143 if sig == signal.SIGTERM else -signal.SIGKILL), err
        if work.exists():  # stopped before its file was complete
            if sig == signal.SIGTERM and not (tmp_path / out).exists():
                line = err.strip()
                assert "\n" not in line and line.startswith("deg: interrupted (SIGTERM): the sweep to")
                assert "--resume" in line and "designs done" in line
                assert not list(work.glob("*.tmp"))  # the parts being written were finished or removed
            assert hidden(tmp_path) == [work.name]  # no half-written file beside it
            res = deg(*sweep_args(out), cwd=tmp_path)  # without --resume: refused, nothing touched
            assert res.returncode == 1 and "add --resume to go on" in res.stderr
            res = deg(*sweep_args(out, "--resume"), cwd=tmp_path)
            assert res.returncode == 0, res.stderr
        else:  # finished (the signal came after): the file is complete, or not begun
            assert code != 0 or (tmp_path / out).exists()
            if not (tmp_path / out).exists():
                assert deg(*sweep_args(out, "--resume"), cwd=tmp_path).returncode == 0
        assert (tmp_path / out).read_bytes() == reference
        assert hidden(tmp_path) == []


def test_a_resume_of_another_sweep_is_refused_and_keeps_what_was_done(tmp_path):
    code, _ = interrupt(tmp_path, "big.parquet", signal.SIGKILL, 0.0, until="part-*.arrow", slow=True)
    assert code == -signal.SIGKILL
    work = tmp_path / ".big.parquet.partial"
    before = sorted(p.name for p in work.iterdir())
    cfg = tmp_path / "other.toml"
    cfg.write_text((ROOT / "configs" / "vhb4910.toml").read_text().replace('L3 = "1 mm"', 'L3 = "2 mm"'))
    for extra, what in [(["--config", str(cfg)], "another config"), (["--method", "lhs", "--sample", "7"], "grid")]:
        res = deg(*sweep_args("big.parquet", "--resume", *extra), cwd=tmp_path)
        assert res.returncode == 1 and res.stderr.count("\n") == 1 and what in res.stderr, res.stderr
        assert sorted(p.name for p in work.iterdir()) == before
    res = deg(*sweep_args("big.parquet", "--force"), cwd=tmp_path)  # started over
    assert res.returncode == 0 and hidden(tmp_path) == []


def test_sigint_is_reported_like_sigterm(tmp_path):
    code, err = interrupt(tmp_path, "big.parquet", signal.SIGINT, 0.3, slow=True)
    assert code == 130 and err.strip().startswith("deg: interrupted (SIGINT)") and err.count("\n") == 1


def test_two_sweeps_to_one_file_do_not_share_its_chunks(tmp_path):
    first = start(*sweep_args("big.parquet"), cwd=tmp_path, slow=True)
    work = tmp_path / ".big.parquet.partial"
    t0 = time.monotonic()
    while not work.exists() and time.monotonic() - t0 < 30:
        time.sleep(0.05)
    second = deg(*sweep_args("big.parquet", "--force"), cwd=tmp_path)
    _, err = first.communicate(timeout=120)
    assert second.returncode == 1 and "another deg is writing the sweep" in second.stderr
    assert first.returncode == 0, err


def test_a_partitioned_sweep_on_dask_resumes_to_the_same_folder(tmp_path):
    pytest.importorskip("dask.distributed")
    grid = ["sweep", "lambda_m=1.5..5:200", "phi_in=0.5 kV..6 kV:200", "--no-plot", "--scheduler", "dask"]
    res = deg(*grid, "--out-data", "ref.parquet", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    proc = start(*grid, "--out-data", "dk.parquet", cwd=tmp_path)
    work = tmp_path / ".dk.parquet.partial"
    t0 = time.monotonic()
    while not list(work.glob("part-*.parquet")) and time.monotonic() - t0 < 60 and proc.poll() is None:
        time.sleep(0.02)
    proc.send_signal(signal.SIGKILL)
    proc.communicate(timeout=60)
    res = deg(*grid, "--out-data", "dk.parquet", "--resume", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    ref, got = tmp_path / "ref.parquet", tmp_path / "dk.parquet"
    assert sorted(p.name for p in got.iterdir()) == sorted(p.name for p in ref.iterdir())
    for p in ref.iterdir():
        assert (got / p.name).read_bytes() == p.read_bytes(), p.name


def test_a_part_cut_short_by_a_lost_machine_is_computed_again(tmp_path, reference):
    """A host crash can leave a part renamed but empty (before its data reached the disk): --resume finds it
    not whole and computes that chunk again; the file is the uninterrupted run's. The record names deg's
    version (a resume by another version is refused)."""
    import json

    code, _ = interrupt(tmp_path, "big.parquet", signal.SIGKILL, 0.0, until="part-*.arrow", slow=True)
    assert code == -signal.SIGKILL
    work = tmp_path / ".big.parquet.partial"
    record = json.loads((work / "_resume.json").read_text())
    assert record["deg"] not in ("", "unknown")
    part = sorted(work.glob("part-*.arrow"))[0]
    part.write_bytes(b"")
    res = deg(*sweep_args("big.parquet", "--resume"), cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert (tmp_path / "big.parquet").read_bytes() == reference


@pytest.mark.parametrize("name, scheduler", [("k.csv", []), ("k.parquet", []), ("f.parquet", ["--scheduler", "dask"])])
def test_a_resume_with_nothing_to_resume_does_not_replace_a_file(tmp_path, name, scheduler):
    """--resume where no sweep to the file was interrupted (a file of the user's, or a sweep that finished) keeps the
    file and exits 1, naming --resume; with --force it is replaced; with no file there a resume just runs."""
    from typer.testing import CliRunner

    from degcli.cli.main import app

    if scheduler:
        pytest.importorskip("distributed")
    pytest.importorskip("pyarrow")
    target = tmp_path / name
    target.write_text("precious\n")
    args = ["sweep", str(ROOT / "configs" / "vhb4910.toml"), "lambda_m=2..5:5", "--no-plot", "--out-data", str(target),
            "--resume", *scheduler]
    res = CliRunner().invoke(app, args)
    assert res.exit_code == 1 and res.stderr.startswith("deg: error: --resume: there is no interrupted sweep to")
    assert res.stderr.count("\n") == 1 and target.read_text() == "precious\n"
    from degcli.design import Design
    from degcli.errors import ParameterError
    from degcli.sweeping import sweep

    with pytest.raises(ParameterError, match="resume: there is no interrupted sweep"):
        sweep(Design.load(ROOT / "configs" / "vhb4910.toml"), "lambda_m=2..5:5", out_data=target, resume=True)
    assert target.read_text() == "precious\n"
    assert CliRunner().invoke(app, args + ["--force"]).exit_code == 0 and target.exists()
    assert "precious" not in (target.read_text(errors="replace") if target.is_file() else "")
    fresh = tmp_path / ("new_" + name)
    assert CliRunner().invoke(app, [*args[:5], str(fresh), *args[6:]]).exit_code == 0 and fresh.exists()


def test_a_resume_asks_about_the_csv_in_its_way_not_its_own_data_file(tmp_path):
    """A real resume (an interrupted sweep waits) with an existing --csv: the refusal names --csv, not the --out-data
    file the resume rewrites; what was done is kept."""
    code, _ = interrupt(tmp_path, "big.parquet", signal.SIGKILL, 0.0, until="part-*.arrow", slow=True)
    assert code == -signal.SIGKILL
    work = tmp_path / ".big.parquet.partial"
    before = sorted(p.name for p in work.iterdir())
    (tmp_path / "x.csv").write_text("precious\n")
    res = deg(*sweep_args("big.parquet", "--resume", "--csv", "x.csv"), cwd=tmp_path)
    assert res.returncode == 1 and res.stderr.startswith("deg: error: --csv: ") and "--out-data" not in res.stderr
    assert (tmp_path / "x.csv").read_text() == "precious\n" and sorted(p.name for p in work.iterdir()) == before
