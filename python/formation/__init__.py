"""Deterministic multi-robot formation control: the batched environment and actor inference.

See docs/python.md. The arrays FormationEnv returns are read-only views of the env's own
buffers (no copy); copy one (np.array(x)) to keep it past the next step.
"""

import json
import os

import numpy as np

from ._formation import Actor, CheckpointError, FormationEnv

__all__ = ["Actor", "CheckpointError", "FormationEnv", "read_run"]


def read_run(run_dir):
    """metrics.jsonl of a training run as a dict: key -> numpy array over the lines.

    A key missing from some lines reads as NaN there (numeric keys) or None (others). A last line
    without its newline is one the trainer is still writing (or was killed writing) and is left
    out, as `formation train --resume` drops it.
    """
    path = os.path.join(run_dir, "metrics.jsonl")
    with open(path, encoding="utf-8") as f:
        lines = f.read().split("\n")
    rows = [json.loads(line) for line in lines[:-1] if line.strip()]
    keys = []
    for row in rows:
        keys.extend(k for k in row if k not in keys)
    columns = {}
    for key in keys:
        values = [row.get(key) for row in rows]
        numeric = all(v is None or (isinstance(v, (int, float)) and not isinstance(v, bool))
                      for v in values)
        if numeric:
            columns[key] = np.array([np.nan if v is None else v for v in values], dtype=np.float64)
        else:
            columns[key] = np.array(values, dtype=object)
    return columns
