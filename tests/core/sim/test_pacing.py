"""The live fleet's pacer: start-up delay, real-time pacing, lockstep waits, time-outs and
the re-sent state 0, driven with explicit wall times (the pacer reads no clock)."""

import pytest

from pe_ros.core.sim.pacing import (
    FINISH,
    RESEND,
    START,
    STEP,
    WAIT,
    Pacer,
    PacingSettings,
)
from pe_ros.core.sim.scenario import SimulationSettings


def pacer(*, rtf: float = 0.0, lockstep: bool = True, start_delay: float = 0.5,
          commanded: tuple[str, ...] = ("p1", "p2")) -> Pacer:
    return Pacer(PacingSettings(dt=0.1, real_time_factor=rtf, lockstep=lockstep,
                                lockstep_timeout=2.0, start_delay=start_delay), commanded)


def tick(p: Pacer, now: float, *, ready: bool = True, done: bool = False,
         first_step: bool = False) -> str:
    return p.tick(now, ready=lambda: ready, done=done, first_step=first_step).action


def started(p: Pacer, now: float = 0.0) -> Pacer:
    assert tick(p, now) == WAIT and tick(p, now + p.settings.start_delay) == START
    p.published(now + p.settings.start_delay)
    return p


def test_starts_only_after_everyone_was_there_for_the_start_delay() -> None:
    p = pacer()
    assert tick(p, 0.0, ready=False) == WAIT
    assert tick(p, 1.0) == WAIT                     # ready from 1.0 on
    assert tick(p, 1.4) == WAIT
    assert tick(p, 1.5) == START
    assert p.started


def test_lockstep_waits_for_every_commanded_vehicle() -> None:
    p = started(pacer())
    assert tick(p, 1.0) == WAIT
    assert p.command("p1") is True                  # as fast as possible: tick at once
    assert tick(p, 1.0) == WAIT
    p.command("p2")
    assert p.tick(1.0, ready=lambda: True, done=False, first_step=False).action == STEP


def test_lockstep_timeout_steps_and_names_the_silent_vehicles() -> None:
    p = started(pacer())                            # published at 0.5
    p.command("p2")
    assert tick(p, 2.4) == WAIT
    t = p.tick(2.5, ready=lambda: True, done=False, first_step=False)
    assert t.action == STEP and t.missing == ("p1",)


def test_state_zero_is_sent_again_while_nobody_answers() -> None:
    p = started(pacer())                            # published at 0.5
    assert tick(p, 0.9, first_step=True) == WAIT
    assert tick(p, 1.1, first_step=True) == RESEND
    p.published(1.1)
    assert tick(p, 1.5, first_step=True) == WAIT
    p.command("p1")                                 # someone answered: no more re-sending
    assert tick(p, 2.0, first_step=True) == WAIT
    assert tick(p, 1.1, first_step=False) == WAIT   # not at step 0: never re-sent


def test_real_time_factor_spaces_the_steps_by_dt_over_rtf() -> None:
    p = started(pacer(rtf=2.0, lockstep=False), now=0.0)   # start at 0.5
    steps = [now for now in (0.5, 0.51, 0.54, 0.55, 0.61, 0.9, 0.91)
             if tick(p, now) == STEP]
    # dt / rtf = 0.05 s; a step late by 0.25 s (at 0.9) is not caught up twice
    assert steps == pytest.approx([0.5, 0.55, 0.61, 0.9])
    assert p.command("p1") is False                 # paced: the timer ticks


def test_finish_is_reported_once() -> None:
    p = started(pacer())
    assert tick(p, 1.0, done=True) == FINISH
    assert tick(p, 1.1, done=True) == WAIT
    assert tick(p, 1.2, done=True) == WAIT


def test_settings_of_a_scenario_keep_its_values_unless_overridden() -> None:
    sim = SimulationSettings(dt=0.05, real_time_factor=4.0, lockstep=True,
                             lockstep_timeout=3.0)
    s = PacingSettings.of(sim)
    assert (s.dt, s.real_time_factor, s.lockstep, s.lockstep_timeout) == (0.05, 4.0, True, 3.0)
    s = PacingSettings.of(sim, real_time_factor=0.0, lockstep=False, start_delay=0.1)
    assert (s.real_time_factor, s.lockstep, s.start_delay) == (0.0, False, 0.1)


def test_a_blocked_executor_does_not_time_out_the_answers_queued_behind_it() -> None:
    """In one process a planner's long first decision blocks the executor past the lockstep
    timeout; the next tick came before its queued answer was taken and stepped state 0 with
    u = 0 ('lockstep timeout at t=0', capture 5.7 s instead of 5.9 s). A tick after a gap
    waits once (no re-send either); the next one times out as before."""
    p = started(pacer())                            # published at 0.5, ticked at 0.5
    assert tick(p, 3.5, first_step=True) == WAIT    # 3 s blocked: wait, do not step
    p.command("p1")
    p.command("p2")                                 # the queued answers
    assert tick(p, 3.51, first_step=True) == STEP
    p.published(3.51)
    assert tick(p, 3.52) == WAIT
    t = p.tick(5.6, ready=lambda: True, done=False, first_step=False)   # starved again: wait
    assert t.action == WAIT
    t = p.tick(5.61, ready=lambda: True, done=False, first_step=False)  # a real timeout
    assert t.action == STEP and t.missing == ("p1", "p2")
