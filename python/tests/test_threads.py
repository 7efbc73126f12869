"""What a Python user expects of a long call: the GIL is released, Ctrl-C
stops it within about a second, and records written so far stay."""

import json
import os
import signal
import threading
import time

import pytest

import basins

# Several seconds on 2 cores under the default protocol (40 x 40 took 9.5 s
# under `fast`, which costs 4x more a pixel): the interrupt comes after the
# first progress report, long before the end.
SLOW = dict(width=80, height=80)


@pytest.fixture(autouse=True)
def ctrl_c_raises():
    """Python's own Ctrl-C handler for each test. A process started in the
    background by a non-interactive shell (`cmd &`) inherits SIGINT ignored,
    and Python then leaves it ignored, so the interrupts below would vanish."""
    before = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, before)


def interrupt_after_progress(runs: int = 1):
    """A progress callback, and a thread that sends SIGINT to this process
    (as Ctrl-C would) once the callback has seen `runs` trajectories finish:
    the interrupt lands while the engine runs, whatever the machine's speed
    (a fixed delay could fire before the first run, or after the last).
    Returns the callback, the thread and when the signal was sent."""
    reported = threading.Event()
    sent = {}

    def progress(done, total):
        if done >= runs:
            reported.set()

    def fire():
        # Bounded so that a run that never reports fails the test, not hangs it.
        if reported.wait(timeout=120):
            sent["at"] = time.monotonic()
            os.kill(os.getpid(), signal.SIGINT)

    thread = threading.Thread(target=fire, daemon=True)
    thread.start()
    return progress, thread, sent


def test_ctrl_c_raises_keyboard_interrupt_within_a_second():
    progress, thread, sent = interrupt_after_progress()
    with pytest.raises(KeyboardInterrupt):
        basins.map(basins.Scene(**SLOW), backend="cpu", progress=progress)  # the default protocol
    raised = time.monotonic()
    thread.join()
    assert "at" in sent, "the map raised before any progress"
    assert raised - sent["at"] < 1.5, f"KeyboardInterrupt came {raised - sent['at']:.2f} s after SIGINT"


def test_an_interrupted_census_keeps_its_records_and_resumes(cli, tmp_path):
    records = tmp_path / "census.jsonl"
    args = dict(seed=2, preset="fast", batch=8, backend="cpu", records=records)
    # Two batches' runs reported: the first batch is on file when the
    # second finishes, and most of the 240 samples are still to run.
    progress, thread, sent = interrupt_after_progress(runs=16)
    with pytest.raises(KeyboardInterrupt):
        basins.census(3, "mono", 240, progress=progress, **args)
    thread.join()
    assert "at" in sent
    kept = records.read_text().splitlines()
    # A header and at least one finished batch, not all of them.
    assert 1 + 8 <= len(kept) < 1 + 240, len(kept)
    r = basins.census(3, "mono", 240, **args)
    assert len(records.read_text().splitlines()) == 1 + 240
    cli("census", "--n", "3", "--sizes", "mono", "--samples", "240", "--seed", "2",
        "--preset", "fast", "--backend", "cpu", "--json", tmp_path / "cli.json")
    want = json.loads((tmp_path / "cli.json").read_text())
    want.pop("elapsed_s")
    got = dict(r.json)
    got.pop("elapsed_s")
    assert got == want


def test_the_gil_is_released_while_a_map_computes():
    ticks = []
    stop = threading.Event()

    def other_python_thread():
        while not stop.is_set():
            ticks.append(time.monotonic())
            time.sleep(0.005)

    t = threading.Thread(target=other_python_thread)
    t.start()
    started = time.monotonic()
    basins.map(basins.Scene(width=24, height=24, preset="fast"), backend="cpu")  # 3.4 s
    elapsed = time.monotonic() - started
    stop.set()
    t.join()
    during = [x for x in ticks if started <= x <= started + elapsed]
    assert elapsed > 0.5, "the map was too quick to tell"
    # Held by the map, the GIL would let the other thread run only every
    # 50 ms at best; free, it ticks every ~5 ms.
    assert len(during) > 0.4 * elapsed / 0.005, (len(during), elapsed)


def test_a_progress_callback_that_raises_stops_the_run():
    def fail(done, total):
        raise RuntimeError("stop here")

    with pytest.raises(RuntimeError, match="stop here"):
        basins.map(basins.Scene(**SLOW), backend="cpu", progress=fail)
