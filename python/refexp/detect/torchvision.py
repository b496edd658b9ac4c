"""`TorchvisionDetector`: torchvision's Mask R-CNN, the paper's detector family."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import DetectorError, MissingExtraError, ModelError, ModelNotFoundError
from .adapters import from_torchvision
from .image import load_image
from .names import coco91_names
from .types import DEFAULT_SCORE_THRESHOLD, Detections

__all__ = ["TorchvisionDetector"]


class TorchvisionDetector:
    """Mask R-CNN ResNet-50-FPN v2 (COCO), the paper's detector family.

    Args:
        weights: "DEFAULT" (torchvision's COCO weights, downloaded once), a path to a saved
            state dict, or None (random weights: plumbing tests only).
        score_threshold: drop detections below it (the authors used 0.3).
        device: a torch device.
    """

    def __init__(
        self,
        weights: str | os.PathLike[str] | None = "DEFAULT",
        score_threshold: float = DEFAULT_SCORE_THRESHOLD,
        device: str = "cpu",
    ) -> None:
        try:
            import torch
            from torchvision.models.detection import (
                MaskRCNN_ResNet50_FPN_V2_Weights,
                maskrcnn_resnet50_fpn_v2,
            )
        except ImportError as e:
            raise MissingExtraError(
                "TorchvisionDetector (torch, torchvision)", "torchvision"
            ) from e
        self.torch = torch
        if weights == "DEFAULT":
            try:
                net = maskrcnn_resnet50_fpn_v2(weights=MaskRCNN_ResNet50_FPN_V2_Weights.DEFAULT)
            except (OSError, RuntimeError, ValueError) as e:  # URLError is an OSError
                raise DetectorError(
                    "cannot fetch torchvision's Mask R-CNN weights (no network?): "
                    f"{type(e).__name__}: {e}; download them once on a connected machine, "
                    "or pass weights='model.pth'"
                ) from None
        else:
            net = maskrcnn_resnet50_fpn_v2(weights=None, weights_backbone=None, num_classes=91)
            if weights is not None:
                p = Path(weights)
                if not p.is_file():
                    raise ModelNotFoundError(f"weights file {str(p)!r} does not exist")
                try:
                    net.load_state_dict(torch.load(p, map_location="cpu", weights_only=True))
                except Exception as e:  # torch raises RuntimeError, pickle errors, ...
                    raise ModelError(f"cannot load Mask R-CNN weights {str(p)!r}: {e}") from e
        self.net = net.eval().to(device)
        self.device = device
        self.score_threshold = score_threshold
        self.names = coco91_names()

    def __call__(self, image: Any) -> Detections:
        im = load_image(image)
        x = self.torch.from_numpy(np.asarray(im, dtype=np.float32) / 255.0).permute(2, 0, 1)
        with self.torch.inference_mode():
            out = self.net([x.to(self.device)])[0]
        return from_torchvision(out, im.size, self.names, self.score_threshold)
