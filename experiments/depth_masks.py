"""Mask helpers shared by the depth diagnostic scripts (numpy only)."""
import numpy as np


def grow_disc(m, r):
    """Boolean mask m grown by a disc of radius r px. np.roll wraps at the border, which is
    harmless on scope images (the black field stop)."""
    out = m.copy()
    for dy in range(-r, r + 1):
        for dx in range(-r, r + 1):
            if dx * dx + dy * dy <= r * r:
                out |= np.roll(np.roll(m, dy, 0), dx, 1)
    return out
