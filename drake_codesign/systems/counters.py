"""Event counters kept as (1,) discrete-state groups of a sampled system."""

from __future__ import annotations


def count_event(discrete_state, index: int) -> None:
    """Adds one to the (1,) counter in discrete-state group ``index`` (inside an update)."""
    counter = discrete_state.get_mutable_vector(index)
    counter.SetAtIndex(0, counter.GetAtIndex(0) + 1.0)
