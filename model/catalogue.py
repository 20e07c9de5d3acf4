"""The default muscle / gesture / CR catalogue of DESIGN.md §2 (paper, figures 1 and 5).

Left/right are as seen in the image (viewer's left). The default CR template with polygons is
data (resources/default_template.json); this module only names things.
"""
from __future__ import annotations

from dataclasses import dataclass

N_MUSCLES = 16


@dataclass(frozen=True)
class Muscle:
    id: int
    name: str
    gesture: str
    default_region: str  # name of the CR in the default template


MUSCLES: tuple[Muscle, ...] = (
    Muscle(0, "frontalis_left", "forehead_raise", "CR0"),
    Muscle(1, "frontalis_medial", "forehead_raise", "CR1"),
    Muscle(2, "frontalis_right", "forehead_raise", "CR2"),
    Muscle(3, "corrugator", "brow_furrow", "CR1"),
    Muscle(4, "orbicularis_oculi_left", "eye_squint", "CR3"),
    Muscle(5, "orbicularis_oculi_right", "eye_squint", "CR4"),
    Muscle(6, "palpebral_left", "eye_blink", "CR3"),
    Muscle(7, "palpebral_right", "eye_blink", "CR4"),
    Muscle(8, "levator_labii", "snarl", "CR7"),
    Muscle(9, "zygomatic_left", "smile", "CR5"),
    Muscle(10, "zygomatic_right", "smile", "CR6"),
    Muscle(11, "risorius_left", "cheek_pinch", "CR5"),
    Muscle(12, "risorius_right", "cheek_pinch", "CR6"),
    Muscle(13, "triangularis_left", "frown", "CR5"),
    Muscle(14, "triangularis_right", "frown", "CR6"),
    Muscle(15, "mentalis", "chin_crinkle", "CR8"),
)

# Calibration order of the gestures (exact strings; DESIGN §2).
GESTURES: tuple[str, ...] = (
    "forehead_raise", "brow_furrow", "eye_squint", "eye_blink", "snarl",
    "smile", "cheek_pinch", "frown", "chin_crinkle",
)

# Human names of the default CRs, for display only.
DEFAULT_REGION_TITLES: dict[str, str] = {
    "CR0": "forehead_left", "CR1": "brow_center", "CR2": "forehead_right",
    "CR3": "eye_left", "CR4": "eye_right", "CR5": "mouth_left",
    "CR6": "mouth_right", "CR7": "nose", "CR8": "chin",
}

PHASES: tuple[str, ...] = ("positive", "apex", "negative")


def muscle_by_name(name: str) -> Muscle:
    for m in MUSCLES:
        if m.name == name:
            return m
    raise KeyError(name)


def muscles_of_gesture(gesture: str) -> tuple[int, ...]:
    return tuple(m.id for m in MUSCLES if m.gesture == gesture)


def gesture_of_muscle(muscle_id: int) -> str:
    return MUSCLES[muscle_id].gesture


def is_gesture(name: str) -> bool:
    return name in GESTURES
