"""Who hears a message: range, loss and relaying, worked out by hand on a line of vehicles."""

from __future__ import annotations

import math

import numpy as np

from hmapsearch.comms.channel import Channel, Message

LINE = np.array([[0, 0], [0, 3], [0, 6]])  # three vehicles 3 cells apart on one row


def _heard(reach=3.0, loss=0.0, relay=False, latency=0, period=1, seed=0, k=0):
    ch = Channel(3, reach, 1.0, 1.0, loss, latency, period, relay, np.random.default_rng(seed))
    msgs = [Message(v, k, tuple(LINE[v]), []) for v in range(3)]
    if ch.due(k):
        ch.send(k, LINE, msgs)
    return ch, {msg.sender: who for msg, who in ch.arrivals(k + latency)}


def test_range_reaches_the_neighbours_only():
    _, heard = _heard(reach=3.0)
    assert heard == {0: (1,), 1: (0, 2), 2: (1,)}
    _, heard = _heard(reach=2.9)
    assert heard == {}
    _, heard = _heard(reach=math.inf)
    assert heard == {0: (1, 2), 1: (0, 2), 2: (0, 1)}


def test_relaying_passes_a_message_along_the_line():
    _, heard = _heard(reach=3.0, relay=True)
    assert heard == {0: (1, 2), 1: (0, 2), 2: (0, 1)}


def test_a_message_is_heard_latency_steps_later_and_only_then():
    ch, heard = _heard(reach=math.inf, latency=4)
    assert heard and all(ch.arrivals(k) == [] for k in range(0, 10))


def test_loss_one_loses_everything_and_loss_is_drawn_per_link():
    ch, heard = _heard(reach=math.inf, loss=1.0)
    assert heard == {} and [who for _, _, who in ch.log] == [(), (), ()]
    lost = 0
    for seed in range(200):
        ch, _ = _heard(reach=math.inf, loss=0.3, seed=seed)
        lost += sum(2 - len(who) for _, _, who in ch.log)
    assert 0.25 < lost / (200 * 6) < 0.35  # 6 links a step, about 30 % lost


def test_the_same_seed_gives_the_same_deliveries_and_broadcasts_follow_the_period():
    a, _ = _heard(loss=0.5, reach=math.inf, seed=3)
    b, _ = _heard(loss=0.5, reach=math.inf, seed=3)
    assert a.log == b.log
    ch = Channel(3, math.inf, 1.0, 1.0, 0.0, 0, 3, False, np.random.default_rng(0))
    assert [k for k in range(7) if ch.due(k)] == [0, 3, 6]
