"""Input conversion shared by the public functions: torch tensors become numpy arrays without
importing torch."""

from __future__ import annotations

from typing import Any

import numpy as np


def as_array(x: Any, keep_lists: bool = False) -> Any:
    """numpy arrays pass through; torch tensors (anything with ``detach`` and ``cpu``) are
    copied to host numpy; other array-likes pass through for the core to convert (or, with
    ``keep_lists``, are returned as a list)."""
    if type(x) is np.ndarray:
        return x.tolist() if keep_lists else x
    if hasattr(x, "detach") and hasattr(x, "cpu") and hasattr(x, "numpy"):
        x = x.detach().cpu().numpy()
    if keep_lists:
        if isinstance(x, (str, bytes)):
            return [x]
        if isinstance(x, np.ndarray):
            return x.reshape(-1).tolist()
        try:
            return list(x)
        except TypeError:
            return [x]
    return x
