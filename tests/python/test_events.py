"""ringleader.events: the one timeline every runtime dispatches from, and events added at run
time (checked with the rules of a scenario file's events)."""

from __future__ import annotations

import threading

import pytest

from ringleader.events import EventHandler, Timeline, dispatch
from ringleader.scenario import EventCfg, ScenarioError
from ringleader.sim import CENTRAL_ACTIONS


def ev(t, action, robot=0, **kw):
    kw.setdefault("position", (0.0, 0.0) if action == "add" else None)
    return EventCfg(t=t, action=action, robot=robot, **kw)


def test_events_come_in_time_order_and_equal_times_in_the_order_given():
    tl = Timeline([ev(5, "kill", 2), ev(1, "freeze", 1), ev(5, "freeze", 3), ev(1, "kill", 1)],
                  robots=[1, 2, 3])
    assert [(e.t, e.action, e.robot) for e in tl] == [
        (1, "freeze", 1), (1, "kill", 1), (5, "kill", 2), (5, "freeze", 3)]
    assert tl.next_t() == 1
    assert tl.pop_due(0.5) is None  # not due yet
    assert tl.pop_due(1.0).action == "freeze"
    assert tl.pop_due(0.9999999999, tol=1e-9).action == "kill"  # due within the tolerance
    assert tl.count("kill") == 1 and tl.count("kill", "freeze", since=6) == 0
    assert [e.robot for e in tl.done] == [1, 1]
    assert tl.pop().robot == 2 and tl.pop().robot == 3 and tl.pop() is None and not tl


def test_ids_are_the_robots_at_the_start_and_every_add():
    tl = Timeline([ev(2, "add", 7)], robots=[1, 2])
    assert tl.ids() == [1, 2, 7]
    tl.add(ev(3, "add", 9))
    assert tl.ids() == [1, 2, 7, 9]


class Recorder(EventHandler):
    def __init__(self):
        self.seen = []

    def on_freeze(self, e, t):
        self.seen.append(("freeze", e.robot, t))

    def on_kill(self, e, t):
        self.seen.append(("kill", e.robot, t))


def test_dispatch_calls_the_handler_method_of_the_action_and_refuses_one_it_lacks():
    h = Recorder()
    dispatch(h, ev(1, "freeze", 4), 1.25)
    dispatch(h, ev(2, "kill", 4), 2.0)
    assert h.seen == [("freeze", 4, 1.25), ("kill", 4, 2.0)]
    assert Recorder.handles("kill") and not Recorder.handles("heal")
    with pytest.raises(ValueError, match="Recorder cannot do 'heal'"):
        dispatch(h, ev(3, "heal"), 3.0)


def test_the_stepper_can_do_what_its_handler_does():
    assert CENTRAL_ACTIONS == ("freeze", "kill", "add")


def test_an_event_added_while_the_run_goes_on_is_taken_in_its_place():
    tl = Timeline([ev(1, "freeze", 1), ev(9, "kill", 2)], robots=[1, 2], source="live")
    assert tl.pop_due(1.0).robot == 1
    tl.add(ev(4, "unfreeze", 1), now=2.0)
    tl.add(ev(9, "freeze", 1), now=2.0)  # the same time as the kill already there: after it
    assert [(e.t, e.action, e.robot) for e in tl] == [(4, "unfreeze", 1), (9, "kill", 2),
                                                     (9, "freeze", 1)]
    assert tl.pop_due(4.0).action == "unfreeze"
    with pytest.raises(ScenarioError, match="cannot freeze robot 2 at t = 9: it was killed"):
        tl.add(ev(9, "freeze", 2), now=5.0)  # after the kill at the same time


@pytest.mark.parametrize("added,now,key,reason", [
    (ev(0.5, "kill", 2), 2.0, "event.t", "t = 0.5 is in the past (now 2)"),
    (ev(3, "kill", 1), 2.0, "event.robot", "cannot kill robot 1 at t = 3: it was killed"),
    (ev(3, "kill", 5), 2.0, "event.robot", "cannot kill robot 5 at t = 3: no such robot"),
    (ev(3, "add", 2), 2.0, "event.robot", "cannot add robot 2 at t = 3: the id is already in use"),
    (ev(3, "resume", 2), 2.0, "event.robot", "cannot resume robot 2 at t = 3: it is not stopped"),
    (ev(3, "partition", groups=((2,), (1,))), 2.0, "event.groups[1][0]",
     "robot 1 does not exist at t = 3 (it was killed)"),
    (ev(3, "kill", 2), 2.0, "event", "would make a later event impossible: cannot freeze robot "
     "2 at t = 9: it was killed"),
    (ev(3, "launch", 2), 2.0, "event.action", "must be one of freeze, kill, add"),
])
def test_an_event_that_cannot_happen_is_refused_with_the_key_and_the_reason(added, now, key,
                                                                              reason):
    tl = Timeline([ev(1, "kill", 1), ev(9, "freeze", 2)], robots=[1, 2], source="live view")
    tl.pop_due(1.0)
    before = list(tl)
    with pytest.raises(ScenarioError) as e:
        tl.add(added, now=now)
    assert e.value.file == "live view" and e.value.key == key
    assert reason in e.value.message
    assert list(tl) == before  # nothing was added


def test_events_added_from_another_thread_are_all_kept_in_order():
    tl = Timeline([], robots=range(1, 201))
    threads = [threading.Thread(target=lambda r=r: tl.add(ev(float(r % 7), "freeze", r)))
               for r in range(1, 201)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    got = list(tl)
    assert len(got) == 200 and sorted(e.robot for e in got) == list(range(1, 201))
    assert [e.t for e in got] == sorted(e.t for e in got)
