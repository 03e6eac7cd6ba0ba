"""The maze-crossing experiment's parts: the in-process closed loop and its pictures."""
