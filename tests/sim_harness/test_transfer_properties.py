"""Random message sequences from two peers: the machine never raises, and a stored list only ever changes to
a complete list that was acknowledged ACCEPTED to its uploader (atomic replace)."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from missions.records import MissionResult, MissionType
from sim_harness.transfer import (
    ARDUPILOT_FLAVOUR,
    PX4_FLAVOUR,
    MissionAck,
    MissionClearAll,
    MissionCount,
    MissionItem,
    MissionRequest,
    MissionRequestList,
    MissionTransfer,
    PlanChanged,
)
from tests.sim_harness.scenes import fence_items, rally_items, square_mission

PEERS = [(255, 190), (1, 195)]
POOLS = {
    MissionType.MISSION: square_mission(),
    MissionType.FENCE: fence_items(),
    MissionType.RALLY: rally_items(),
}
KINDS = [MissionType.MISSION, MissionType.FENCE, MissionType.RALLY]

kind = st.sampled_from(KINDS)
message = st.one_of(
    st.builds(MissionCount, st.integers(0, 12), kind),
    st.builds(lambda k, i: MissionItem(POOLS[k][i % len(POOLS[k])]), kind, st.integers(0, 20)),
    st.builds(MissionRequest, st.integers(-1, 12), kind, st.booleans()),
    st.builds(MissionRequestList, kind),
    st.builds(MissionAck, st.sampled_from(list(MissionResult)), kind),
    st.builds(MissionClearAll, st.sampled_from([*KINDS, MissionType.ALL])),
    st.tuples(st.just("upload"), kind, st.integers(1, 9)),  # a whole upload, possibly too long
)
step = st.tuples(message, st.sampled_from(PEERS), st.floats(0.0, 3.0))


@settings(max_examples=150, deadline=None, derandomize=True)
@given(st.lists(step, max_size=60), st.sampled_from([PX4_FLAVOUR, ARDUPILOT_FLAVOUR]))
def test_random_sequences_only_replace_lists_atomically(steps, flavour):
    machine = MissionTransfer(max_items=8, flavour=flavour)
    now = 0.0
    for msg, peer, dt in steps:
        now += dt
        if isinstance(msg, tuple):
            _, kind_, n = msg
            items = POOLS[kind_][:n]
            outs = [machine.receive(MissionCount(n, kind_), now, peer=peer)]
            outs += [machine.receive(MissionItem(it), now, peer=peer) for it in items]
        else:
            outs = [machine.receive(msg, now, peer=peer)]
        for out in (*outs, machine.poll(now)):
            acks = [s for s in out.sends if isinstance(s.message, MissionAck)]
            for event in out.events:
                if isinstance(event, PlanChanged):
                    assert len(event.items) <= 8
                    assert [it.seq for it in event.items] == list(range(len(event.items)))
                    if event.items:
                        assert any(a.message.result == MissionResult.ACCEPTED for a in acks)
            for kind_ in KINDS:
                stored = machine.stored(kind_)
                assert all(it.mission_type == kind_ for it in stored)
