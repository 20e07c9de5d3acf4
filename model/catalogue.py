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


# ---- co-articulation pseudo-muscles (issue 16 §6) ------------------------------------------
# A CR may hold a *combination* of its own muscles (a wide smile fires zygomatic and risorius
# together) as one more trained state, a pseudo-muscle. In files a combination is written as
# its muscles' catalogue names joined by "+" ("zygomatic_left+risorius_left"); its calibration
# gesture is its muscles' gestures joined by "+" in muscle-id order ("smile+cheek_pinch").
# In memory it has an id past the 16 muscles that encodes its muscles, so the id alone names
# it: PSEUDO_BASE + the bit mask of its muscle ids (2 or more bits).
COMBINE = "+"
PSEUDO_BASE = N_MUSCLES


def pseudo_id(muscles) -> int:
    """The pseudo-muscle id of a combination of two or more distinct muscle ids."""
    ids = sorted({int(m) for m in muscles})
    if len(ids) < 2 or not all(0 <= m < N_MUSCLES for m in ids):
        raise ValueError(f"a combination needs two or more distinct muscle ids 0..{N_MUSCLES - 1}, "
                         f"got {list(muscles)}")
    return PSEUDO_BASE + sum(1 << m for m in ids)


def is_pseudo(muscle_id: int) -> bool:
    return muscle_id >= PSEUDO_BASE


def components(muscle_id: int) -> tuple[int, ...]:
    """The muscles a state id stands for: itself for a muscle, the combined ones (by id) for a
    pseudo-muscle, () for neutral (-1)."""
    if muscle_id < 0:
        return ()
    if muscle_id < PSEUDO_BASE:
        return (int(muscle_id),)
    mask = int(muscle_id) - PSEUDO_BASE
    return tuple(m for m in range(N_MUSCLES) if mask >> m & 1)


def muscle_name(muscle_id: int) -> str:
    """A muscle's catalogue name, or a combination's "name+name" (also the file name part)."""
    return COMBINE.join(MUSCLES[m].name for m in components(muscle_id))


def combination_gesture(muscle_id: int) -> str:
    """The calibration gesture of a pseudo-muscle: its muscles' gestures joined by "+"."""
    return COMBINE.join(MUSCLES[m].gesture for m in components(muscle_id))


def parse_combination(text: object) -> int:
    """The pseudo-muscle id of "name+name[+...]"; ValueError saying what is wrong."""
    if not isinstance(text, str) or COMBINE not in text or len(text) > 1024:
        raise ValueError(f"a combination is muscle names joined by {COMBINE!r} (e.g. "
                         f'"zygomatic_left+risorius_left"), got {str(text)[:60]!r}')
    names = text.split(COMBINE)
    known = {m.name: m.id for m in MUSCLES}
    unknown = [n for n in names if n not in known]
    if unknown:
        raise ValueError(f"combination {text!r} names unknown muscle {unknown[0]!r}")
    if len(set(names)) != len(names):
        raise ValueError(f"combination {text!r} names a muscle twice")
    return pseudo_id(known[n] for n in names)


def muscle_id_of_name(name: str) -> int:
    """A muscle's or a combination's id from muscle_name(); KeyError when it names neither."""
    if COMBINE in name:
        try:
            return parse_combination(name)
        except ValueError:
            raise KeyError(name) from None
    return muscle_by_name(name).id


def is_combination_gesture(name: object) -> bool:
    """Two or more distinct catalogue gestures joined by "+" (a pseudo-muscle's gesture)."""
    if not isinstance(name, str) or COMBINE not in name:
        return False
    parts = name.split(COMBINE)
    return len(set(parts)) == len(parts) and all(p in GESTURES for p in parts)


def is_label_gesture(name: object) -> bool:
    """A gesture a labelled segment may name: a catalogue one or a combination of them."""
    return name in GESTURES or is_combination_gesture(name)
