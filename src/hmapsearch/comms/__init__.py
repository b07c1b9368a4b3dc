"""Networked vehicles over a real channel: a belief per vehicle, limited and lossy messages.

With a ``[comms]`` table in a scenario every vehicle keeps its own density, search map (eq. 12)
and static prior, and knows the others' looks, cells and planned paths only through the
messages that reached it (:mod:`hmapsearch.comms.channel`); late looks are merged exactly
(:mod:`hmapsearch.comms.belief`); each vehicle plans PPP on its own belief
(:mod:`hmapsearch.comms.engine`). Without ``[comms]`` nothing changes.
"""

from hmapsearch.comms.config import CommsConfig

__all__ = ["CommsConfig"]
