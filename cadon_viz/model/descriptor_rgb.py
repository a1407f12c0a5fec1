"""A picture of a descriptor image: its three principal components as RGB.

The training log's descriptor pictures use it; it is a pure tensor function.
"""

from __future__ import annotations

import numpy as np
import torch


def descriptors_to_rgb(descriptors: torch.Tensor) -> np.ndarray:
    """``uint8 (H, W, 3)`` picture of a ``(D, H, W)`` descriptor image.

    With D > 3 the three principal components are shown; each channel is
    stretched to [0, 255] over its 1st to 99th percentile.
    """
    dim, height, width = descriptors.shape
    x = descriptors.float().reshape(dim, -1).T  # (N, D)
    if dim > 3:
        x = x - x.mean(0, keepdim=True)
        sample = x[:: max(1, x.shape[0] // 20000)]
        _, _, V = torch.linalg.svd(sample, full_matrices=False)
        x = x @ V[:3].T
    elif dim < 3:
        x = torch.cat([x, x.new_zeros(x.shape[0], 3 - dim)], dim=1)
    sample = x[:: max(1, x.shape[0] // 20000)]
    low = torch.quantile(sample, 0.01, dim=0)
    high = torch.quantile(sample, 0.99, dim=0)
    x = ((x - low) / (high - low).clamp_min(1e-6)).clamp(0, 1)
    return (x.reshape(height, width, 3) * 255).round().to(torch.uint8).cpu().numpy()
