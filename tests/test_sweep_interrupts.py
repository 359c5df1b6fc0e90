"""A sweep that loses nothing: Ctrl-C keeps what finished and exits 130 without a traceback (SIGTERM
the same, exit 143, its pool workers stopped); a
second sweep on a busy folder is refused and leaves the first unharmed; a corrupt stored trial
and the records of a changed scenario file are set aside and run again; a full disk exits 1
with nothing stored corrupt; after a SIGKILL of the bench or of a pool worker, a resume
completes the sweep and equals an uninterrupted run."""

import csv
import errno
import json
import multiprocessing
import os
from pathlib import Path
import signal
import subprocess
import sys
import threading
import time

import pytest

from dct_drake import sweep
from dct_drake.sweep.executors import LocalExecutor
from dct_drake.sweep.store import (
    OutputBusy, StoreError, load_done, locked_out_dir, write_atomically)

BENCH = ["-m", "dct_drake.cli", "bench", "--scenarios", "translation_zigzag",
         "rotation_fast_reversal", "--methods", "pbvs,ibvs", "--attempts", "2", "--workers", "2",
         "--duration", "3"]


def _records(out):
    return sorted(Path(out).glob("trials/*/*/*.json"))


def _terminal_signals():
    """In the child before exec: SIGINT as a terminal's foreground job has it. A process
    started from a script's background job (or a test runner's worker) inherits SIGINT
    ignored, and Python then leaves Ctrl-C ignored."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _start(out, cwd, *extra):
    return subprocess.Popen([sys.executable, *BENCH, "--out", str(out), *extra], cwd=cwd,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True, preexec_fn=_terminal_signals)


def _wait_for(predicate, timeout_s, poll_s=0.2):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(poll_s)
    return False


def test_a_second_sweep_on_a_locked_folder_is_refused(tmp_path):
    with locked_out_dir(tmp_path / "out"):
        with pytest.raises(OutputBusy, match=f"in use by a running sweep \\(pid {os.getpid()}\\)"):
            with locked_out_dir(tmp_path / "out"):
                pass
    with locked_out_dir(tmp_path / "out"):  # Free again once the first is done.
        pass


def test_a_bench_on_a_busy_out_is_refused_in_one_line_and_the_holder_is_unharmed(tmp_path,
                                                                                  capsys):
    out = tmp_path / "out"
    with locked_out_dir(out):  # This process is the running sweep.
        assert _bench([*BENCH[3:], "--out", str(out)]) == 2
        refused = capsys.readouterr().err
        assert "is in use by a running sweep" in refused and "Traceback" not in refused
        assert (out / ".lock").read_text().strip() == str(os.getpid())
    assert not _records(out)


@pytest.mark.closed_loop
def test_ctrl_c_keeps_what_finished_exits_130_and_a_resume_completes(tmp_path):
    out = tmp_path / "out"
    # The Ctrl-C comes as soon as the first trial is stored (polled every 20 ms): 7 trials of
    # 1 s, about 5 s on one worker, are left, so it cannot come after the bench ended. (1 s,
    # not BENCH's 3 s: the resume runs those 7 again.)
    one_worker = ["--workers", "1", "--duration", "1"]
    first = _start(out, tmp_path, *one_worker)
    try:
        assert _wait_for(lambda: len(_records(out)) >= 1, 240, poll_s=0.02), \
            first.stderr.read()
        os.killpg(first.pid, signal.SIGINT)  # Ctrl-C reaches the whole process group.
        _, err = first.communicate(timeout=60)
    finally:
        if first.poll() is None:
            os.killpg(first.pid, signal.SIGKILL)
    assert first.returncode == 130, err
    assert "Traceback" not in err and "interrupted" in err
    kept = _records(out)
    assert 1 <= len(kept) < 8
    resumed = subprocess.run([sys.executable, *BENCH, "--out", str(out), *one_worker],
                             cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert resumed.returncode == 0, resumed.stderr
    assert f"resuming: {len(kept)} of 8 trials" in resumed.stderr
    assert len(_records(out)) == 8


# --- Stored records: corrupt, a full disk, a changed scenario. ------------------------------

SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"
WALL_CLOCK = ("wall_time_s", "realtime_factor", "cpu_time_s")
"""results.csv columns that depend on the machine's speed, not on the trial."""


def _bench(argv):
    return sweep.main(argv)


def _results(out):
    """results.csv of ``out`` without the wall-clock columns, row by row."""
    with open(Path(out) / "results.csv", newline="") as f:
        return [{k: v for k, v in row.items() if k not in WALL_CLOCK}
                for row in csv.DictReader(f)]


def _files(folder):
    return sorted(p.name for p in Path(folder).iterdir())


def test_a_corrupt_stored_trial_is_set_aside_run_again_and_reported(tmp_path, capsys):
    out = tmp_path / "out"
    argv = ["--scenarios", "translation_zigzag", "--methods", "pbvs", "--attempts", "6",
            "--workers", "0", "--duration", "0.2", "--out", str(out)]
    assert _bench(argv) == 0
    first = _results(out)
    folder = out / "trials" / "translation_zigzag+plant=kinematic" / "pbvs"
    record = json.loads((folder / "5.json").read_text())
    no_wall_time = {k: v for k, v in record.items() if k != "wall_time_s"}
    broken = {
        "0.json": (folder / "0.json").read_bytes()[:300],  # Cut short.
        "1.json": b"\0" * 64,  # Zeros, as a crash can leave.
        "2.json": b"[1, 2]\n",
        "3.json": json.dumps(dict(no_wall_time, attempt=3, seed=3)).encode(),
        "4.json": (folder / "5.json").read_bytes(),  # Attempt 5's record in place 4.
        "5.json": json.dumps(dict(record, metrics="oops")).encode(),
    }
    for name, data in broken.items():
        (folder / name).write_bytes(data)
    (folder / ".1.json.4242.tmp").write_text('{"half": ')  # Left by a kill mid-write.
    capsys.readouterr()

    assert _bench(argv) == 0
    printed = capsys.readouterr()
    assert "6 trial(s) run, 0 resumed, 0 raised, 6 corrupt record(s) set aside and run " \
        "again;" in printed.out
    err = printed.err
    problems = {
        "0.json": "not JSON, cut short? (",
        "1.json": "not JSON, cut short? (Expecting value at line 1)",
        "2.json": "a JSON list, not a record (an object)",
        "3.json": "no 'wall_time_s' field",
        "4.json": "the record of another trial (attempt 5, not 4)",
        "5.json": "'metrics' is \"oops\", of the wrong type",
    }
    for name, problem in problems.items():
        line = f"bench: {folder / name}: {problem}"
        assert line in err, name
        assert f"moved to {name}.corrupt-1, the trial runs again" in err
        # Nothing is lost: the bad file is kept as it was, a good record is in its place.
        assert (folder / f"{name}.corrupt-1").read_bytes() == broken[name]
        assert json.loads((folder / name).read_text())["attempt"] == int(name[0])
    assert ".1.json.4242.tmp" not in _files(folder)
    assert _results(out) == first


def _disk_full(path, text):
    """Writes the first half of ``text`` to ``path``, then fails as a full disk does."""
    with open(path, "w") as f:
        f.write(text[: len(text) // 2])
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))


def test_a_failed_write_keeps_the_old_file_and_leaves_no_temporary(tmp_path):
    path = tmp_path / "0.json"
    path.write_text('{"old": 1}\n')
    with pytest.raises(StoreError, match=f"cannot write {path}: No space left on device"):
        write_atomically(path, lambda tmp: _disk_full(tmp, '{"new": 2}\n' * 100))
    # A kill mid-write (here a KeyboardInterrupt from inside the write) does the same.
    with pytest.raises(KeyboardInterrupt):
        write_atomically(path, lambda tmp: (tmp.write_text('{"ne'), _raise(KeyboardInterrupt)))
    assert _files(tmp_path) == ["0.json"] and path.read_text() == '{"old": 1}\n'
    write_atomically(path, lambda tmp: tmp.write_text('{"new": 2}\n'))
    assert _files(tmp_path) == ["0.json"] and path.read_text() == '{"new": 2}\n'


def _raise(error):
    raise error


def test_a_full_disk_exits_1_in_one_line_with_nothing_stored_corrupt(tmp_path, capsys,
                                                                     monkeypatch):
    out = tmp_path / "out"
    argv = ["--scenarios", "translation_zigzag", "--methods", "pbvs", "--attempts", "3",
            "--workers", "0", "--duration", "0.2", "--out", str(out)]
    real_write_text = Path.write_text
    records = []

    def write_text(self, text, *args, **kwargs):
        # The second trial's record fills the disk, half written.
        if self.name.endswith(".tmp") and ".json." in self.name:
            records.append(self.name)
            if len(records) == 2:
                _disk_full(self, text)
        return real_write_text(self, text, *args, **kwargs)

    monkeypatch.setattr(Path, "write_text", write_text)
    assert _bench(argv) == 1
    err = capsys.readouterr().err
    assert "Traceback" not in err
    folder = out / "trials" / "translation_zigzag+plant=kinematic" / "pbvs"
    (message,) = [line for line in err.splitlines() if "No space left" in line]
    assert message == (f"dct-drake bench: --out {out}: cannot write {folder / '1.json'}: No "
                       "space left on device; the trials stored before stay valid (a re-run "
                       "resumes from them)")
    # The record stored before is valid, the half-written one is gone, the lock is free.
    assert _files(folder) == ["0.json", "0.npz"]
    (task, *_) = sweep.make_tasks(
        sweep.resolve_scenarios([(SCENARIOS / "translation_zigzag.yaml", None)],
                                duration_s=0.2), ["pbvs"], 1,
        duration_s=0.2, variants=[(("plant", "kinematic"),)])
    assert load_done(out, task)["attempt"] == 0
    with locked_out_dir(out):
        pass
    monkeypatch.setattr(Path, "write_text", real_write_text)
    assert _bench(argv) == 0
    assert "resuming: 1 of 3 trials" in capsys.readouterr().err


def test_a_changed_scenario_file_runs_its_trials_again_keeping_the_old_records(tmp_path,
                                                                                capsys):
    scenario = tmp_path / "zigzag.yaml"
    text = (SCENARIOS / "translation_zigzag.yaml").read_text().replace(
        "demonstration: demos/", f"demonstration: {SCENARIOS}/demos/")
    scenario.write_text(text)
    out = tmp_path / "out"
    argv = ["--scenarios", str(scenario), "--methods", "pbvs", "--attempts", "2",
            "--workers", "0", "--duration", "0.2", "--out", str(out)]
    assert _bench(argv) == 0
    folder = out / "trials" / "translation_zigzag+plant=kinematic" / "pbvs"
    old = {name: (folder / name).read_bytes() for name in ("0.json", "0.npz", "1.json")}
    old_digest = json.loads(old["0.json"])["scenario_digest"]
    capsys.readouterr()

    # A changed field: the old records are not this scenario's trials; they run again.
    assert "max_joint_speed: 1.0472" in text
    scenario.write_text(text.replace("max_joint_speed: 1.0472", "max_joint_speed: 0.9"))
    assert _bench(argv) == 0
    printed = capsys.readouterr()
    (new_digest,) = {json.loads((folder / f"{a}.json").read_text())["scenario_digest"]
                     for a in (0, 1)}
    assert len(new_digest) == len(old_digest) == 16 and new_digest != old_digest
    assert (f"bench: translation_zigzag ({scenario}) is not the scenario that 2 stored "
            f"trial(s) ran (digest {old_digest}, now {new_digest}: its file or --duration "
            "changed); they run again") in printed.err
    assert "2 trial(s) run, 0 resumed, 0 raised, 2 record(s) of a changed scenario set " \
        "aside and run again;" in printed.out
    for name, data in old.items():
        assert (folder / f"{name}.scenario-{old_digest}-1").read_bytes() == data
    # Unchanged since: every trial is done, nothing more is set aside.
    assert _bench(argv) == 0
    printed = capsys.readouterr()
    assert "0 trial(s) run, 2 resumed, 0 raised;" in printed.out
    assert len(_files(folder)) == 6


# --- SIGKILL of the bench and of a pool worker. ---------------------------------------------

KILLED = ["--scenarios", "translation_zigzag", "--methods", "pbvs,ibvs", "--attempts", "3",
          "--duration", "0.3"]
"""The sweep the kill tests interrupt: 6 trials."""


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    """results.csv (``_results``) of the ``KILLED`` sweep run start to end."""
    out = tmp_path_factory.mktemp("uninterrupted") / "out"
    assert sweep.main([*KILLED, "--workers", "0", "--out", str(out)]) == 0
    return _results(out)


def _kill_run(command, cwd, out, kill):
    """Starts ``command``, calls ``kill(pid)`` once the first record is stored, and returns the
    finished process's exit code, stdout and stderr."""
    bench = subprocess.Popen(command, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             text=True, start_new_session=True)
    try:
        assert _wait_for(lambda: _records(out), 180, poll_s=0.02), bench.stderr.read()
        kill(bench.pid)
        printed, err = bench.communicate(timeout=120)
    finally:
        if bench.poll() is None:
            os.killpg(bench.pid, signal.SIGKILL)
    return bench.returncode, printed, err


def test_a_resume_after_sigkill_of_the_bench_equals_an_uninterrupted_run(tmp_path,
                                                                         uninterrupted):
    out = tmp_path / "out"
    command = [sys.executable, "-m", "dct_drake.cli", "bench", *KILLED, "--workers", "0",
               "--out", str(out)]
    code, _, err = _kill_run(command, tmp_path, out, lambda pid: os.kill(pid, signal.SIGKILL))
    assert code == -signal.SIGKILL, err
    kept = len(_records(out))
    assert 1 <= kept < 6
    resumed = subprocess.run(command, cwd=tmp_path, capture_output=True, text=True,
                             timeout=300)
    assert resumed.returncode == 0, resumed.stderr
    assert f"resuming: {kept} of 6 trials" in resumed.stderr
    assert len(_records(out)) == 6
    assert _results(out) == uninterrupted


def _pool_workers(pid):
    """The pids of the worker processes of the local pool of the bench ``pid``."""
    workers = []
    for entry in Path("/proc").iterdir():
        try:
            parent = int((entry / "stat").read_text().rsplit(")", 1)[1].split()[1])
            command = (entry / "cmdline").read_bytes()
        except (OSError, ValueError, IndexError):
            continue
        if parent == pid and b"spawn_main" in command:
            workers.append(int(entry.name))
    return workers


def _alive(pid):
    """Whether process ``pid`` runs (a zombie, exited but not reaped, does not)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return False
    return state != "Z"


@pytest.mark.closed_loop
def test_sigterm_of_the_bench_keeps_what_finished_stops_its_workers_and_exits_143(tmp_path):
    out = tmp_path / "out"
    bench = _start(out, tmp_path)
    try:
        assert _wait_for(lambda: len(_records(out)) >= 1, 240), bench.stderr.read()
        workers = _pool_workers(bench.pid)
        assert workers
        os.kill(bench.pid, signal.SIGTERM)  # The bench alone, as `kill PID` does.
        _, err = bench.communicate(timeout=60)
    finally:
        if bench.poll() is None:
            os.killpg(bench.pid, signal.SIGKILL)
    assert bench.returncode == 143, err
    assert "Traceback" not in err and "terminated; the trials finished are stored" in err
    assert _wait_for(lambda: not any(_alive(w) for w in workers), 20), workers
    assert 1 <= len(_records(out)) < 8


def test_sigkill_of_a_pool_worker_loses_its_trials_only_and_a_resume_completes(
        tmp_path, uninterrupted):
    out = tmp_path / "out"
    command = [sys.executable, "-m", "dct_drake.cli", "bench", *KILLED, "--workers", "2",
               "--out", str(out)]

    def kill_a_worker(pid):
        (worker, _) = _pool_workers(pid)
        os.kill(worker, signal.SIGKILL)

    code, printed, err = _kill_run(command, tmp_path, out, kill_a_worker)
    assert code == 1, err
    assert "Traceback" not in err
    # The trials running when the worker died are lost, said so; the others ran on.
    lost = [line for line in err.splitlines()
            if "not run: BrokenProcessPool: a worker process died" in line]
    assert 1 <= len(lost) <= 2, err
    kept = len(_records(out))
    assert kept == 6 - len(lost)
    assert f"{6 - len(lost)} trial(s) run, 0 resumed, 0 raised, {len(lost)} lost" in printed
    resumed = subprocess.run(command, cwd=tmp_path, capture_output=True, text=True,
                             timeout=300)
    assert resumed.returncode == 0, resumed.stderr
    assert f"resuming: {kept} of 6 trials" in resumed.stderr
    assert _results(out) == uninterrupted


def _run_or_die(task):
    """A pool task: ``"die"`` kills its worker process (as the kernel's OOM killer would)."""
    if task == "die":
        os.kill(os.getpid(), signal.SIGKILL)
    return {"task": task}


def test_a_dead_worker_loses_the_trials_running_and_the_pool_goes_on():
    tasks = [0, 1, "die", 3, 4, 5]
    done = list(LocalExecutor(workers=2).run(tasks, function=_run_or_die))
    assert sorted(str(d.task) for d in done) == sorted(str(t) for t in tasks)
    lost = [d.task for d in done if d.record is None]
    # The dying trial, and at most the one the other worker was running then (which one
    # depends on the machine's load).
    assert "die" in lost and len(lost) <= 2
    assert all(d.record == {"task": d.task} for d in done if d.task not in lost)
    # Workers that die on every trial: two pools in a row finish none, the rest are lost.
    done = list(LocalExecutor(workers=2).run(["die"] * 5, function=_run_or_die))
    assert [d.record for d in done] == [None] * 5
    assert [d.lost for d in done].count("two pools in a row broke before finishing a "
                                        "trial") == 1


def _manager_threads():
    """The live threads of ``concurrent.futures``' process pools (their manager threads)."""
    import concurrent.futures.process

    return [thread for thread in threading.enumerate()
            if isinstance(thread, concurrent.futures.process._ExecutorManagerThread)]


def test_an_interrupted_pool_is_wound_up_before_the_interrupt_goes_on():
    """Ctrl-C in the sweep: the pool's manager thread has ended when the KeyboardInterrupt
    leaves the executor. Left running, it closes its wake-up pipe while the interpreter's exit
    writes to it (``concurrent.futures.process._python_exit``), a traceback after exit 130."""
    assert not _manager_threads()
    others = set(multiprocessing.active_children())
    runs = LocalExecutor(workers=1).run([0.0, 60.0, 60.0], function=time.sleep)
    first = next(runs)
    assert first.task == 0.0 and first.record is None and not first.lost
    workers = [p for p in multiprocessing.active_children() if p not in others]
    assert len(workers) == 1 and workers[0].is_alive()  # in its 60 s sleep
    with pytest.raises(KeyboardInterrupt):
        runs.throw(KeyboardInterrupt())
    assert not _manager_threads()
    # The sleep was stopped, not waited for: the worker ended by SIGTERM, not by returning.
    assert workers[0].exitcode == -signal.SIGTERM
