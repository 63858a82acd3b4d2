"""Ranging sources: how a robot turns the target's image box into a position (or, without range, a bearing)."""
