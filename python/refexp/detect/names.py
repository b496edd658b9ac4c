"""Class names of the COCO detectors."""

from __future__ import annotations

__all__ = ["coco91_names"]


def coco91_names() -> list[str]:
    """torchvision's COCO category list (91 ids, 'N/A' in the gaps, '__background__' at 0)."""
    return list(_COCO91)


_COCO91_WORDS = (
    "__background__ person bicycle car motorcycle airplane bus train truck boat "
    "traffic_light fire_hydrant N/A stop_sign parking_meter bench bird cat dog horse sheep "
    "cow elephant bear zebra giraffe N/A backpack umbrella N/A N/A handbag tie suitcase "
    "frisbee skis snowboard sports_ball kite baseball_bat baseball_glove skateboard "
    "surfboard tennis_racket bottle N/A wine_glass cup fork knife spoon bowl banana apple "
    "sandwich orange broccoli carrot hot_dog pizza donut cake chair couch potted_plant bed "
    "N/A dining_table N/A N/A toilet N/A tv laptop mouse remote keyboard cell_phone "
    "microwave oven toaster sink refrigerator N/A book clock vase scissors teddy_bear "
    "hair_drier toothbrush"
)
_COCO91 = tuple(w.replace("_", " ") if w != "__background__" else w for w in _COCO91_WORDS.split())
