"""Co-articulation regions (CRs) and CR templates (regions.json, DESIGN §4).

A Region is a polygon in the coordinates of the neutral (pose reference) frame plus the catalogue
muscles it holds. Masks are rasterised with cv2.fillPoly from the vertices rounded to pixel
coordinates; everything derived from a region (bbox, pixel_index, feather) comes from that mask,
so training, analysis and compositing see exactly the same pixels.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

import resources
from model.aligned import aligned_empty
from model.catalogue import MUSCLES, N_MUSCLES, components, is_pseudo, muscle_name, parse_combination
from model.errors import RegionError
from model.fileio import MAX_IMAGE_PIXELS, atomic_write_json, read_json
from model.names import name_problem

DEFAULT_TEMPLATE_PATH = Path(resources.__file__).parent / "default_template.json"
# Input limits, checked while parsing: a template has at most one CR per muscle.
MAX_REGIONS = 64
MAX_VERTICES = 10_000
MAX_FRAME_SIDE = 16384
MAX_COMBINATIONS = 64   # pseudo-muscles of one CR


@dataclass
class Region:
    name: str
    muscles: tuple[int, ...]
    polygon: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    # Pseudo-muscle ids (model.catalogue.pseudo_id) of the combinations of its own muscles that
    # the CR is trained on as states of their own; regions.json "combinations" (optional).
    combinations: tuple[int, ...] = ()

    def __post_init__(self) -> None:
        self.muscles = tuple(int(m) for m in self.muscles)
        self.polygon = np.asarray(self.polygon, dtype=np.float64).reshape(-1, 2)
        self.combinations = tuple(int(c) for c in self.combinations)

    def mask(self, frame_size: tuple[int, int]) -> np.ndarray:
        """bool (h, w): True under the polygon."""
        w, h = frame_size
        canvas = np.zeros((h, w), np.uint8)
        cv2.fillPoly(canvas, [np.round(self.polygon).astype(np.int32)], 1)
        return canvas.astype(bool)

    def bbox(self, frame_size: tuple[int, int]) -> tuple[int, int, int, int]:
        """(x0, y0, x1, y1) of the masked pixels, exclusive, clipped to the frame."""
        mask = self.mask(frame_size)
        if not mask.any():
            raise RegionError(f"region {self.name}: its polygon covers no pixel of the "
                              f"{frame_size[0]}x{frame_size[1]} frame")
        x, y, bw, bh = cv2.boundingRect(mask.astype(np.uint8))
        return x, y, x + bw, y + bh

    def pixel_index(self, frame_size: tuple[int, int]) -> np.ndarray:
        """int64 flat indices into the (h, w) frame of the masked pixels, in raster order.

        Every masked pixel lies inside bbox(), so this is also "the pixels under the mask inside
        the bounding box, in raster order" of DESIGN §1 step 3, addressed in the whole frame.
        """
        index = np.flatnonzero(self.mask(frame_size)).astype(np.int64)
        if index.size == 0:
            raise RegionError(f"region {self.name}: its polygon covers no pixel of the "
                              f"{frame_size[0]}x{frame_size[1]} frame")
        return index

    def feather(self, frame_size: tuple[int, int], width: float = 10) -> np.ndarray:
        """float32 (h, w) blend mask: 1.0 deep inside, falling linearly to 0 at the polygon edge
        over a `width`-pixel border (inward, so a sample never bleeds outside its CR)."""
        mask = self.mask(frame_size)
        if width <= 0:
            return mask.astype(np.float32)
        # Padded so the frame border counts as outside only where the polygon actually touches
        # it; both buffers aligned, so that every run gives the same bits (model.aligned).
        padded = aligned_empty((mask.shape[0] + 2, mask.shape[1] + 2), np.uint8)
        padded[...] = 0
        padded[1:-1, 1:-1] = mask
        distance = aligned_empty(padded.shape, np.float32)
        cv2.distanceTransform(padded, cv2.DIST_L2, cv2.DIST_MASK_PRECISE, dst=distance)
        return np.clip(distance[1:-1, 1:-1] / float(width), 0.0, 1.0).astype(np.float32)

    def to_dict(self) -> dict:
        d = {"name": self.name, "muscles": list(self.muscles),
             "polygon": [[float(x), float(y)] for x, y in self.polygon]}
        if self.combinations:   # absent when none: older templates round-trip unchanged
            d["combinations"] = [muscle_name(c) for c in self.combinations]
        return d


@dataclass
class Template:
    frame_size: tuple[int, int]
    regions: list[Region]

    def __post_init__(self) -> None:
        self.frame_size = (int(self.frame_size[0]), int(self.frame_size[1]))

    def region(self, name: str) -> Region:
        for r in self.regions:
            if r.name == name:
                return r
        raise RegionError(f"no region named {name!r} in the template "
                          f"(regions: {', '.join(self.names()) or 'none'})")

    def names(self) -> list[str]:
        return [r.name for r in self.regions]

    def region_of_muscle(self, muscle: int) -> Region | None:
        for r in self.regions:
            if muscle in r.muscles:
                return r
        return None

    def union_bbox(self) -> tuple[int, int, int, int]:
        """Smallest box holding every CR's bbox (the analyser's warp ROI)."""
        boxes = np.array([r.bbox(self.frame_size) for r in self.regions])
        return (int(boxes[:, 0].min()), int(boxes[:, 1].min()),
                int(boxes[:, 2].max()), int(boxes[:, 3].max()))

    def validate(self) -> None:
        problems = self.problems()
        if problems:
            raise RegionError("; ".join(problems))

    def problems(self) -> list[str]:
        w, h = self.frame_size
        problems: list[str] = []
        if w <= 0 or h <= 0:
            problems.append(f"frame_size {w}x{h} is not a positive size")
        elif max(w, h) > MAX_FRAME_SIDE or w * h > MAX_IMAGE_PIXELS:
            problems.append(f"frame_size {w}x{h} is larger than allowed ({MAX_FRAME_SIDE} a side, "
                            f"{MAX_IMAGE_PIXELS} pixels)")
            return problems
        if len(self.regions) > MAX_REGIONS:
            return problems + [f"{len(self.regions)} regions, more than the {MAX_REGIONS} allowed"]
        seen_names: set[str] = set()
        owner: dict[int, str] = {}
        for r in self.regions:
            where = f"region {r.name!r}"
            if (problem := name_problem("region", r.name)) is not None:
                problems.append(problem)
                continue
            where = f"region {r.name}"
            if r.name in seen_names:
                problems.append(f"{where}: the name is used by more than one region")
            seen_names.add(r.name)
            problems.extend(_polygon_problems(r, w, h))
            if not r.muscles:
                problems.append(f"{where}: holds no muscle")
            for m in r.muscles:
                if not 0 <= m < N_MUSCLES:
                    problems.append(f"{where}: unknown muscle id {m} (ids are 0..{N_MUSCLES - 1})")
                elif m in owner and owner[m] != r.name:
                    problems.append(f"{where}: muscle {m} ({MUSCLES[m].name}) is already in "
                                    f"region {owner[m]}; a muscle belongs to one CR")
                else:
                    owner[m] = r.name
            problems.extend(_same_gesture_problems(r))
            problems.extend(_combination_problems(r))
        return problems

    def to_dict(self) -> dict:
        return {"frame_size": list(self.frame_size), "regions": [r.to_dict() for r in self.regions]}

    @classmethod
    def from_dict(cls, d: object, source: str = "regions") -> Template:
        """Parse and validate; RegionError names `source` and the region at fault."""
        if not isinstance(d, dict):
            raise RegionError(f"{source}: expected a JSON object with frame_size and regions")
        size = d.get("frame_size")
        if (not isinstance(size, list) or len(size) != 2
                or not all(isinstance(v, int) and not isinstance(v, bool) for v in size)):
            raise RegionError(f"{source}: frame_size must be [width, height] integers, got {str(size)[:40]}")
        raw_regions = d.get("regions")
        if not isinstance(raw_regions, list):
            raise RegionError(f"{source}: regions must be a list")
        if not raw_regions:
            raise RegionError(f"{source}: the template has no regions (it needs at least one CR)")
        if len(raw_regions) > MAX_REGIONS:
            raise RegionError(f"{source}: {len(raw_regions)} regions, more than the {MAX_REGIONS} "
                              "allowed")
        template = cls(tuple(size), [_region_from_dict(r, i, source) for i, r in enumerate(raw_regions)])
        problems = template.problems()
        if problems:
            raise RegionError(f"{source}: " + "; ".join(problems))
        return template

    @classmethod
    def load(cls, path: str | Path) -> Template:
        return cls.from_dict(read_json(path, RegionError, "the CR template"), source=str(path))

    def save(self, path: str | Path) -> None:
        self.validate()
        atomic_write_json(path, self.to_dict())

    def renamed(self, old: str, new: str) -> Template:
        """A copy with region `old` named `new` (the GUI's rename goes through here, so it gets
        the one name rule); RegionError when `new` is not a valid, free region name."""
        if (problem := name_problem("region", new)) is not None:
            raise RegionError(f"region {old}: {problem}")
        if new != old and new in self.names():
            raise RegionError(f"region {old}: the new name {new!r} is taken by another CR")
        self.region(old)
        return Template(self.frame_size, [Region(new if r.name == old else r.name, r.muscles,
                                                 r.polygon.copy(), r.combinations)
                                          for r in self.regions])


def _region_from_dict(r: object, i: int, source: str) -> Region:
    if not isinstance(r, dict):
        raise RegionError(f"{source}: region #{i} is not an object")
    name = r.get("name")
    if not isinstance(name, str) or not name:
        raise RegionError(f"{source}: region #{i} has no name (a non-empty string)")
    if (problem := name_problem("region", name)) is not None:
        raise RegionError(f"{source}: region #{i}: {problem}")
    muscles = r.get("muscles")
    if (not isinstance(muscles, list) or len(muscles) > N_MUSCLES
            or not all(isinstance(m, int) and not isinstance(m, bool) for m in muscles)):
        raise RegionError(f"{source}: region {name}: muscles must be a list of at most "
                          f"{N_MUSCLES} catalogue ids")
    polygon = r.get("polygon")
    if isinstance(polygon, list) and len(polygon) > MAX_VERTICES:
        raise RegionError(f"{source}: region {name}: polygon has {len(polygon)} vertices, more "
                          f"than the {MAX_VERTICES} allowed")
    if (not isinstance(polygon, list)
            or not all(isinstance(p, list) and len(p) == 2
                       and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in p)
                       for p in polygon)):
        raise RegionError(f"{source}: region {name}: polygon must be a list of [x, y] numbers")
    return Region(name, tuple(muscles), np.array(polygon, dtype=np.float64).reshape(-1, 2),
                  _combinations_from_list(r.get("combinations", []), name, source))


def _combinations_from_list(raw: object, name: str, source: str) -> tuple[int, ...]:
    """regions.json "combinations": a list of muscle names joined by "+", e.g.
    ["zygomatic_left+risorius_left"]; RegionError naming the region otherwise."""
    if not isinstance(raw, list) or len(raw) > MAX_COMBINATIONS:
        raise RegionError(f"{source}: region {name}: combinations must be a list of at most "
                          f"{MAX_COMBINATIONS} muscle names joined by '+', e.g. "
                          f'["zygomatic_left+risorius_left"]')
    try:
        return tuple(parse_combination(text) for text in raw)
    except ValueError as err:
        raise RegionError(f"{source}: region {name}: {err}") from None


def _combination_problems(r: Region) -> list[str]:
    """A combination joins two or more muscles of its own CR, once."""
    problems, seen = [], set()
    for c in r.combinations:
        if not is_pseudo(c) or len(components(c)) < 2 or c >= (1 << N_MUSCLES) + N_MUSCLES:
            problems.append(f"region {r.name}: combination id {c} is not a combination of muscles")
            continue
        outside = [MUSCLES[m].name for m in components(c) if m not in r.muscles]
        if outside:
            problems.append(f"region {r.name}: combination {muscle_name(c)} combines "
                            f"{', '.join(outside)}, not a muscle of {r.name} (only muscles of "
                            f"the same CR combine)")
        elif c in seen:
            problems.append(f"region {r.name}: combination {muscle_name(c)} is listed twice")
        seen.add(c)
    return problems


def _polygon_problems(r: Region, w: int, h: int) -> list[str]:
    where = f"region {r.name}"
    if len(r.polygon) < 3:
        return [f"{where}: polygon has {len(r.polygon)} vertices, needs at least 3"]
    if not np.isfinite(r.polygon).all():
        return [f"{where}: polygon has a non-finite vertex"]
    # A vertex on the far edge (x == w) is allowed: the mask is clipped to the frame anyway.
    outside = (r.polygon[:, 0] < 0) | (r.polygon[:, 0] > w) | (r.polygon[:, 1] < 0) | (r.polygon[:, 1] > h)
    if outside.any():
        x, y = r.polygon[np.argmax(outside)]
        return [f"{where}: polygon vertex ({x:g}, {y:g}) is outside the {w}x{h} frame"]
    if cv2.contourArea(np.round(r.polygon).astype(np.float32)) < 1.0:
        return [f"{where}: polygon encloses no area"]
    return []


def _same_gesture_problems(r: Region) -> list[str]:
    """Two muscles of one gesture in one CR would both be active in every frame of that gesture,
    which breaks the one-active-muscle-per-CR assumption the classifier relies on."""
    by_gesture: dict[str, list[int]] = {}
    for m in r.muscles:
        if 0 <= m < N_MUSCLES:
            by_gesture.setdefault(MUSCLES[m].gesture, []).append(m)
    return [f"region {r.name}: muscles {', '.join(map(str, ms))} are all exercised by gesture {g}; "
            f"a CR can hold only one muscle per gesture"
            for g, ms in by_gesture.items() if len(ms) > 1]


def load_default_template() -> Template:
    return Template.load(DEFAULT_TEMPLATE_PATH)


def difference_image(neutral: np.ndarray, apex: np.ndarray, laplacian: bool, ksize: int = 3) -> np.ndarray:
    """float32 apex − neutral, of the raw images or of their Laplacians (what the classifier sees)."""
    neutral = np.asarray(neutral, np.float32)
    apex = np.asarray(apex, np.float32)
    if neutral.shape != apex.shape:
        raise RegionError(f"difference image: neutral {neutral.shape} and apex {apex.shape} "
                          f"frames differ in size")
    diff = apex - neutral
    if laplacian:
        # The Laplacian is linear, so the difference of Laplacians is the Laplacian of the difference.
        diff = cv2.Laplacian(diff, cv2.CV_32F, ksize=ksize)
    return diff


def merge_rois(rois: list[Region]) -> list[Region]:
    """Merge ROIs whose polygon masks intersect (transitively) into CRs.

    A merged CR takes the name of its first ROI, the union of the muscles and the convex hull of
    all the polygons' vertices; ROIs that touch nothing are returned unchanged, in input order.
    """
    if not rois:
        return []
    all_vertices = np.concatenate([r.polygon for r in rois])
    canvas_size = (int(np.ceil(all_vertices[:, 0].max())) + 2, int(np.ceil(all_vertices[:, 1].max())) + 2)
    masks = np.stack([r.mask(canvas_size).ravel() for r in rois]).astype(np.float32)
    overlaps = (masks @ masks.T) > 0
    group = _connected_groups(overlaps)
    merged: list[Region] = []
    for g in dict.fromkeys(group):
        members = [r for r, gi in zip(rois, group) if gi == g]
        if len(members) == 1:
            merged.append(members[0])
            continue
        points = np.concatenate([r.polygon for r in members]).astype(np.float32)
        hull = cv2.convexHull(points).reshape(-1, 2).astype(np.float64)
        muscles = tuple(sorted({m for r in members for m in r.muscles}))
        combinations = tuple(dict.fromkeys(c for r in members for c in r.combinations))
        merged.append(Region(members[0].name, muscles, hull, combinations))
    return merged


def _connected_groups(adjacency: np.ndarray) -> list[int]:
    """Label of each node's connected component (label = smallest member index)."""
    n = len(adjacency)
    label = list(range(n))
    for i in range(n):
        stack = [i]
        while stack:
            j = stack.pop()
            for k in np.flatnonzero(adjacency[j]):
                if label[k] > label[i]:
                    label[k] = label[i]
                    stack.append(int(k))
    return label
