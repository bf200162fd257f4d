"""A recording's collisions and deposits, whichever way it carries them: one message per event
(/eruption/collisions, /eruption/deposits) or batches of them (the node's and ``simulate``'s
``events: batched``: ballistic_sim_msgs/Collisions and Deposits, one per state tick). Readers (Rerun
export, deposit statistics, ``compare``) take events from here, so they read both kinds of files alike.
"""
from __future__ import annotations

from typing import Iterator

# per-event type -> (its batch type, the batch's field holding the events)
BATCHED = {"ballistic_sim_msgs/msg/Collision": ("ballistic_sim_msgs/msg/Collisions", "collisions"),
           "ballistic_sim_msgs/msg/Deposit": ("ballistic_sim_msgs/msg/Deposits", "deposits")}
COLLISION, DEPOSIT = BATCHED


def event_topics(rec, type_name: str) -> list[str]:
    """The recording's topics that carry events of ``type_name`` (one per message, or batched)."""
    return [name for name, info in rec.topics.items() if info.type_name in (type_name, BATCHED[type_name][0])]


def read_events(rec, type_name: str) -> Iterator[tuple[str, object]]:
    """(topic, message of ``type_name``) for every event in the recording, in log-time order; a batch's
    events in the batch's order, under the batch's topic."""
    from ..ros.topics import message_class

    one, (batch, field) = message_class(type_name), BATCHED[type_name]
    batch_class = message_class(batch)
    for m in rec.messages(event_topics(rec, type_name)):
        if m.type_name == batch:
            yield from ((m.topic, e) for e in getattr(rec.decode(m, batch_class), field))
        else:
            yield m.topic, rec.decode(m, one)
