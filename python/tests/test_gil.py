"""The GIL is released while the library computes: another Python thread keeps running."""

from __future__ import annotations

import threading
import time

import fusebot
from fusebot import sim


def ticks_while(work) -> int:
    """How often the main thread ran (about once a millisecond) while `work` ran in another
    thread; about 0 if `work` held the GIL throughout."""
    done = threading.Event()
    errors = []

    def run():
        try:
            work()
        except BaseException as e:  # re-raised below
            errors.append(e)
        finally:
            done.set()

    t = threading.Thread(target=run)
    t.start()
    time.sleep(0.05)
    ticks = 0
    while not done.is_set():
        ticks += 1
        time.sleep(0.001)
    t.join()
    if errors:
        raise errors[0]
    return ticks


def test_a_simulated_search_releases_the_gil():
    scenario = sim.Scenario("table1/untagged", seed=3)
    started = time.monotonic()
    ticks = ticks_while(lambda: sim.run_episode(scenario, "largest-first", analytic=True))
    took_ms = 1000 * (time.monotonic() - started)
    assert took_ms > 200, "the episode was too short to tell"
    assert ticks > took_ms / 20, (ticks, took_ms)


def test_planning_releases_the_gil(scan_dir):
    started = time.monotonic()
    ticks = ticks_while(lambda: [fusebot.plan(scan_dir, analytic=True) for _ in range(3)])
    took_ms = 1000 * (time.monotonic() - started)
    assert ticks > took_ms / 20, (ticks, took_ms)
