"""Character databases: a neutral drawing plus one RGBA sample per CR state (DESIGN §1 step 5).

A character is a folder an artist can open in Krita:

    NAME/
      character.json      manifest (format "coart-character", format_version, name, template,
                          levels, neutral, rects, samples)
      neutral.png         the neutral drawing, RGB or RGBA, any size
      samples/<region>_<muscle name>_<level>.png   RGBA, the size of the region's rectangle
                          (a sample painted on the whole canvas is accepted and cut to the rect)
      swaps/<set>/<region>_<muscle name>_<level>.png   the samples of a swap set (optional)

Swap sets (Character Animator's swap sets, issue 16 §1): named alternative sample sets, each
covering some CRs (e.g. "surprised" for the palpebral CRs) with its own samples for the same
states and rects; a state the set does not fill shows the base sample. The manifest lists them
under "swap_sets": {set: {"regions": [CR, ...], "samples": {region: {muscle: {level: file}}}}},
written only when there is one, so a character without swap sets is stored exactly as before.

Inside a project the same files are the project's assets (model/project.py, model/storage.py):
each PNG under a content-addressed name beside its plain one
(``samples/CR0_frontalis_left_1.<hash>.png``), saved in the project's transaction, and the
folder's ``character.json`` written after the commit names them, so the folder still opens in
Krita or as a standalone character. The project's manifest is what counts: a PNG painted over
in place is noticed (its checksum changed) and kept as the new drawing.

A CR state is (region, muscle id, level) with level k in 1..L covering intensities
((k-1)/L, k/L]. Characters are actor-independent: one made for a template's regions and muscles
plays any performance analysed with that template.
"""
from __future__ import annotations

import io
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from model.catalogue import MUSCLES, N_MUSCLES, components, muscle_id_of_name, muscle_name, \
    parse_combination
from model.errors import CharacterError
from model.fileio import atomic_write_bytes, atomic_write_json, read_json

FORMAT = "coart-character"
FORMAT_VERSION = 1
MANIFEST = "character.json"
NEUTRAL_FILE = "neutral.png"
SAMPLES_DIR = "samples"
SWAPS_DIR = "swaps"
DEFAULT_LEVELS = 4
MAX_LEVELS = 64                 # more intensity steps than anyone paints; bounds the grid
MOSTLY_EMPTY = 0.5        # below this fraction of states drawn, Perform warns
MAX_PIXELS = 64 * 1024 * 1024   # a larger "drawing" is refused before it is decoded (PNG bombs)
BUNDLED_DIR = Path(__file__).resolve().parent.parent / "characters"

State = tuple[str, int, int]          # (region name, muscle id, level 1..L)
Rect = tuple[int, int, int, int]      # (x, y, w, h) in the character's own pixels


@dataclass(frozen=True)
class CharacterRegion:
    name: str
    muscles: tuple[int, ...]
    combinations: tuple[int, ...] = ()   # pseudo-muscle ids: one more row of states each

    @property
    def slots(self) -> tuple[int, ...]:
        """The muscle ids of its states: its muscles, then its pseudo-muscles."""
        return self.muscles + self.combinations


def level_of(intensity: float, levels: int) -> int:
    """Level k in 1..levels with intensity in ((k-1)/L, k/L]; 0 for a neutral (zero) intensity."""
    if intensity <= 0.0:
        return 0
    return min(levels, max(1, math.ceil(intensity * levels - 1e-9)))


def level_centre(level: int, levels: int) -> float:
    return (level - 0.5) / levels


def sample_filename(region: str, muscle: int, level: int) -> str:
    # A pseudo-muscle's "a+b" is written "a-b" in file names (project asset names have no "+").
    return f"{region}_{muscle_name(muscle).replace('+', '-')}_{level}.png"


def to_rgba(img: np.ndarray, what: str) -> np.ndarray:
    """uint8 (H, W), (H, W, 3) or (H, W, 4) -> contiguous RGBA uint8; CharacterError otherwise."""
    a = np.asarray(img)
    if a.dtype != np.uint8:
        raise CharacterError(f"{what}: image must be uint8, got {a.dtype}")
    if a.ndim == 2:
        a = np.repeat(a[:, :, None], 3, axis=2)
    if a.ndim != 3 or a.shape[2] not in (3, 4) or a.shape[0] < 1 or a.shape[1] < 1:
        raise CharacterError(f"{what}: expected an (H, W), (H, W, 3) or (H, W, 4) image, got {a.shape}")
    if a.shape[2] == 3:
        a = np.concatenate([a, np.full(a.shape[:2] + (1,), 255, np.uint8)], axis=2)
    return np.ascontiguousarray(a)


def read_png_rgba(path: Path) -> np.ndarray:
    """An image file as RGBA; never follows a link, refuses images of more than MAX_PIXELS."""
    path = Path(path)
    if path.is_symlink():
        raise CharacterError(f"{path}: is a symbolic link; character files are not read "
                             "through links")
    from PIL import Image   # here, not at import: headless analysis reads no image
    try:
        with Image.open(path) as im:
            w, h = im.size
            if w * h > MAX_PIXELS:
                raise CharacterError(f"{path}: {w}x{h} pixels is too large for a character "
                                     f"drawing (at most {MAX_PIXELS // (1024 * 1024)} Mpixel)")
            im.load()
            return np.asarray(im.convert("RGBA"), dtype=np.uint8).copy()
    except FileNotFoundError:
        raise CharacterError(f"{path}: file missing") from None
    except CharacterError:
        raise
    except Image.DecompressionBombError as err:
        raise CharacterError(f"{path}: refused, too large to decode ({err})") from None
    except (OSError, ValueError, SyntaxError, EOFError, MemoryError) as err:
        raise CharacterError(f"{path}: not a readable PNG ({err})") from None
    except Exception as err:  # Pillow raises many types for hostile bytes
        raise CharacterError(f"{path}: not a readable PNG ({type(err).__name__})") from None


def png_bytes(rgba: np.ndarray) -> bytes:
    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(rgba, "RGBA").save(buf, format="PNG", optimize=True)
    return buf.getvalue()


@dataclass
class SwapSet:
    """An alternative sample set for the CRs in `regions` (see the module docstring)."""
    name: str
    regions: tuple[str, ...]
    samples: dict[State, np.ndarray] = field(default_factory=dict)   # RGBA, rect-sized
    _view: object = field(default=None, repr=False, compare=False)


def swap_filename(swap: str, region: str, muscle: int, level: int) -> str:
    return f"{SWAPS_DIR}/{swap}/{sample_filename(region, muscle, level)}"


@dataclass
class Character:
    name: str
    regions: list[CharacterRegion]
    neutral: np.ndarray                      # RGBA uint8 (H, W, 4)
    rects: dict[str, Rect]
    levels: int = DEFAULT_LEVELS
    samples: dict[State, np.ndarray] = field(default_factory=dict)   # RGBA, rect-sized
    path: Path | None = None
    problems: list[str] = field(default_factory=list)   # damaged samples flagged at load
    revision: int = 0                        # bumped by every edit; compositors rebuild on change
    swap_sets: dict[str, SwapSet] = field(default_factory=dict)   # name -> set, in creation order

    # ---- construction ------------------------------------------------------------------
    @classmethod
    def new(cls, name: str, template, neutral: np.ndarray, rects: dict[str, Rect] | None = None,
            levels: int = DEFAULT_LEVELS) -> "Character":
        """An empty character for `template` (a model.regions.Template or anything with .regions
        of objects with .name/.muscles). Without rects, each CR's rectangle is the template
        polygon's bounding box scaled from the template frame to the neutral drawing."""
        neutral = to_rgba(neutral, f"character {name!r}: neutral drawing")
        regions = [CharacterRegion(r.name, tuple(int(m) for m in r.muscles),
                                   tuple(getattr(r, "combinations", ()))) for r in template.regions]
        if rects is None:
            rects = scaled_template_rects(template, neutral.shape[1], neutral.shape[0])
        ch = cls(name=name, regions=regions, neutral=neutral, rects=dict(rects), levels=levels)
        ch.validate_layout()
        return ch

    def validate_layout(self) -> None:
        where = f"character {self.name!r}"
        if type(self.levels) is not int or not 1 <= self.levels <= MAX_LEVELS:
            raise CharacterError(f"{where}: levels must be a whole number 1..{MAX_LEVELS}, "
                                 f"got {str(self.levels)[:40]}")
        seen: set[str] = set()
        h, w = self.neutral.shape[:2]
        for r in self.regions:
            if r.name in seen:
                raise CharacterError(f"{where}: region {r.name!r} listed twice")
            seen.add(r.name)
            if not r.muscles or any(not 0 <= m < N_MUSCLES for m in r.muscles):
                raise CharacterError(f"{where}: region {r.name!r} has unknown muscles {list(r.muscles)}")
            if any(not set(components(c)) <= set(r.muscles) or len(components(c)) < 2
                   for c in r.combinations):
                raise CharacterError(f"{where}: region {r.name!r} has a combination of muscles "
                                     f"it does not hold")
            if r.name not in self.rects:
                raise CharacterError(f"{where}: region {r.name!r} has no placement rectangle")
            x, y, rw, rh = self.rects[r.name]
            if rw < 1 or rh < 1 or x < 0 or y < 0 or x + rw > w or y + rh > h:
                raise CharacterError(f"{where}: rectangle of region {r.name!r} {list(self.rects[r.name])} "
                                     f"lies outside the {w}x{h} neutral drawing")
        extra = set(self.rects) - seen
        if extra:
            raise CharacterError(f"{where}: rectangles for unknown regions {sorted(extra)}")

    # ---- queries -----------------------------------------------------------------------
    @property
    def size(self) -> tuple[int, int]:
        """(width, height) of the neutral drawing."""
        return self.neutral.shape[1], self.neutral.shape[0]

    def region(self, name: str) -> CharacterRegion:
        for r in self.regions:
            if r.name == name:
                return r
        raise CharacterError(f"character {self.name!r} has no region {name!r}")

    def states(self, region: str | None = None) -> list[State]:
        """Every CR state (filled or not), region by region, muscle by muscle, level by level."""
        regions = self.regions if region is None else [self.region(region)]
        return [(r.name, m, k) for r in regions for m in r.slots for k in range(1, self.levels + 1)]

    def has_sample(self, region: str, muscle: int, level: int) -> bool:
        return (region, muscle, level) in self.samples

    def fill_count(self, region: str) -> tuple[int, int]:
        """(filled, total) states of one CR."""
        states = self.states(region)
        return sum(s in self.samples for s in states), len(states)

    def emptiness_warning(self) -> str | None:
        """A line for the performer when most of the face cannot move: fewer than
        MOSTLY_EMPTY of the states drawn (a CR without any sample stays neutral while playing,
        so a nearly empty character plays as a blank face). None when enough is drawn."""
        counts = {r.name: self.fill_count(r.name) for r in self.regions}
        filled = sum(f for f, _ in counts.values())
        total = sum(t for _, t in counts.values())
        if total == 0 or filled >= MOSTLY_EMPTY * total:
            return None
        blank = [name for name, (f, _) in counts.items() if f == 0]
        still = (f"; {', '.join(blank)} {'has' if len(blank) == 1 else 'have'} none and "
                 f"will stay neutral" if blank else "")
        return (f"{self.name} has {filled} of {total} states drawn{still}. Draw or populate "
                f"them on the Character page.")

    def fits(self, template) -> list[str]:
        """Problems that stop this character playing performances analysed with `template`."""
        mine = {r.name: set(r.muscles) for r in self.regions}
        problems = []
        for r in template.regions:
            if r.name not in mine:
                problems.append(f"character {self.name!r} has no region {r.name!r}")
            elif set(r.muscles) != mine[r.name]:
                problems.append(f"character {self.name!r}: region {r.name!r} has muscles "
                                f"{sorted(mine[r.name])}, the template has {sorted(r.muscles)}")
        return problems

    def check_fits(self, template) -> None:
        problems = self.fits(template)
        if problems:
            raise CharacterError("; ".join(problems))

    # ---- edits (the GUI's undo commands call these) ------------------------------------
    def set_sample(self, region: str, muscle: int, level: int, image: np.ndarray) -> None:
        """Store a sample; it must be the region rectangle's size or the whole canvas (then cut)."""
        self._check_state(region, muscle, level)
        what = f"character {self.name!r}: sample {sample_filename(region, muscle, level)}"
        sample = self._fit_to_rect(region, to_rgba(image, what), what)
        # Never the caller's array: a stored sample is only replaced, never changed in place,
        # which is what lets a compositor keep the layers of the samples that did not change.
        self.samples[(region, muscle, level)] = sample.copy() if sample is image else sample
        self.revision += 1

    def clear_sample(self, region: str, muscle: int, level: int) -> np.ndarray | None:
        """Remove a sample; returns the old one (for undo) or None."""
        old = self.samples.pop((region, muscle, level), None)
        if old is not None:
            self.revision += 1
        return old

    def set_rect(self, region: str, rect: Rect) -> None:
        """Move a CR's placement rectangle; samples of another size are cut or padded."""
        self.region(region)
        old = self.rects[region]
        self.rects[region] = tuple(int(v) for v in rect)
        try:
            self.validate_layout()
        except CharacterError:
            self.rects[region] = old
            raise
        _fit_samples(self.samples, region, self.rects[region])
        for swap in self.swap_sets.values():
            _fit_samples(swap.samples, region, self.rects[region])
        self.revision += 1

    def set_neutral(self, image: np.ndarray) -> None:
        neutral = to_rgba(image, f"character {self.name!r}: neutral drawing")
        old, self.neutral = self.neutral, neutral
        try:
            self.validate_layout()
        except CharacterError:
            self.neutral = old
            raise
        self.revision += 1

    def rename(self, name: str) -> None:
        if not name or "/" in name or "\\" in name:
            raise CharacterError(f"character name {name!r} must be non-empty and contain no slash")
        self.name = name
        self.revision += 1

    def duplicate(self, name: str, path: str | Path | None = None) -> "Character":
        """A deep copy under a new name (saved to `path` when given)."""
        copy = Character(name=self.name, regions=list(self.regions), neutral=self.neutral.copy(),
                         rects=dict(self.rects), levels=self.levels,
                         samples={s: img.copy() for s, img in self.samples.items()})
        copy.swap_sets = {n: SwapSet(n, s.regions, {k: v.copy() for k, v in s.samples.items()})
                          for n, s in self.swap_sets.items()}
        copy.rename(name)
        if path is not None:
            copy.save(path)
        return copy

    def _check_state(self, region: str, muscle: int, level: int) -> None:
        r = self.region(region)
        if muscle not in r.slots:
            raise CharacterError(f"character {self.name!r}: muscle {muscle} does not act in region {region!r}")
        if not 1 <= level <= self.levels:
            raise CharacterError(f"character {self.name!r}: level {level} outside 1..{self.levels}")

    def _fit_to_rect(self, region: str, img: np.ndarray, what: str) -> np.ndarray:
        x, y, w, h = self.rects[region]
        if img.shape[:2] == (h, w):
            return img
        if img.shape[:2] == self.neutral.shape[:2]:
            return img[y:y + h, x:x + w].copy()
        raise CharacterError(f"{what}: size {img.shape[1]}x{img.shape[0]} is neither the {w}x{h} "
                             f"rectangle of region {region!r} nor the whole drawing")

    # ---- swap sets (alternative sample sets per CR, issue 16 §1) -------------------------
    def swap_set(self, name: str) -> SwapSet:
        found = self.swap_sets.get(name)
        if found is None:
            raise CharacterError(f"character {self.name!r} has no swap set {name!r}")
        return found

    def _check_swap_name(self, name: str) -> None:
        from model.names import name_problem
        problem = name_problem("swap set", name)
        if problem is not None:
            raise CharacterError(f"character {self.name!r}: {problem}")
        if name in self.swap_sets:
            raise CharacterError(f"character {self.name!r} already has a swap set {name!r}")

    def _check_swap_regions(self, name: str, regions) -> tuple[str, ...]:
        regions = tuple(regions)
        known = [r.name for r in self.regions]
        unknown = [r for r in regions if r not in known]
        if not regions or unknown or len(set(regions)) != len(regions):
            raise CharacterError(f"character {self.name!r}: swap set {name!r} must cover one or "
                                 f"more distinct CRs of {known}, got {list(regions)}")
        return tuple(r for r in known if r in regions)     # the character's order

    def check_swap_set(self, name: str, regions=None) -> None:
        """CharacterError unless `name` (covering `regions`, when given) can be a new swap set:
        editors check before they push an undo step."""
        self._check_swap_name(name)
        if regions is not None:
            self._check_swap_regions(name, regions)

    def set_swap_regions(self, name: str, regions) -> dict[State, np.ndarray]:
        """Change the CRs a swap set covers; returns the samples of the CRs it no longer covers
        (dropped; for undo)."""
        swap = self.swap_set(name)
        swap.regions = self._check_swap_regions(name, regions)
        dropped = {s: img for s, img in swap.samples.items() if s[0] not in swap.regions}
        for state in dropped:
            del swap.samples[state]
        self.revision += 1
        return dropped

    def add_swap_set(self, name: str, regions) -> SwapSet:
        """A new, empty swap set covering `regions` (every state falls back to the base)."""
        self._check_swap_name(name)
        swap = SwapSet(name, self._check_swap_regions(name, regions))
        self.swap_sets[name] = swap
        self.revision += 1
        return swap

    def insert_swap_set(self, swap: SwapSet) -> None:
        """Put a removed swap set (the object itself, samples and all) back: undo of remove."""
        self._check_swap_name(swap.name)
        self._check_swap_regions(swap.name, swap.regions)
        self.swap_sets[swap.name] = swap
        self.revision += 1

    def remove_swap_set(self, name: str) -> SwapSet:
        swap = self.swap_set(name)
        del self.swap_sets[name]
        self.revision += 1
        return swap

    def rename_swap_set(self, old: str, new: str) -> None:
        swap = self.swap_set(old)
        if new == old:
            return
        self._check_swap_name(new)
        # keep the creation order
        self.swap_sets = {new if n == old else n: s for n, s in self.swap_sets.items()}
        swap.name = new
        self.revision += 1

    def set_swap_sample(self, name: str, region: str, muscle: int, level: int,
                        image: np.ndarray) -> None:
        """Store a swap set's sample (the rect's size or the whole canvas, as set_sample)."""
        swap = self.swap_set(name)
        self._check_state(region, muscle, level)
        if region not in swap.regions:
            raise CharacterError(f"character {self.name!r}: swap set {name!r} does not cover "
                                 f"region {region!r} (it covers {list(swap.regions)})")
        what = f"character {self.name!r}: swap set {name!r} sample {sample_filename(region, muscle, level)}"
        swap.samples[(region, muscle, level)] = self._fit_to_rect(region, to_rgba(image, what), what)
        self.revision += 1

    def clear_swap_sample(self, name: str, region: str, muscle: int, level: int) -> np.ndarray | None:
        """Remove a swap set's sample (the state falls back to the base); the old one or None."""
        old = self.swap_set(name).samples.pop((region, muscle, level), None)
        if old is not None:
            self.revision += 1
        return old

    def sample_of(self, state: State, swap: str | None = None) -> np.ndarray | None:
        """The sample a state shows with swap set `swap` on: the set's own where it covers the
        CR and fills the state, else the base sample (None when neither is painted)."""
        found = self.swap_sets.get(swap) if swap is not None else None
        if found is not None and state[0] in found.regions and state in found.samples:
            return found.samples[state]
        return self.samples.get(state)

    def swap_view(self, name: str) -> "SwapSetView":
        """The set seen as a character (its CRs, its samples): what the Character page edits
        when the grid shows a swap set. One view per set object, so editors can cache by it."""
        swap = self.swap_set(name)
        if swap._view is None or swap._view.base is not self:
            swap._view = SwapSetView(self, swap)
        return swap._view

    def swap_images(self) -> dict[str, np.ndarray]:
        """Every swap-set sample under its file name (relative to the character folder)."""
        return {swap_filename(swap.name, *state): img
                for swap in self.swap_sets.values() for state, img in swap.samples.items()}

    def _swap_manifest(self) -> dict:
        if not self.swap_sets:
            return {}
        out = {}
        for swap in self.swap_sets.values():
            samples: dict[str, dict[str, dict[str, str]]] = {}
            for (region, muscle, level) in sorted(swap.samples):
                samples.setdefault(region, {}).setdefault(MUSCLES[muscle].name, {})[str(level)] = \
                    swap_filename(swap.name, region, muscle, level)
            out[swap.name] = {"regions": list(swap.regions), "samples": samples}
        return {"swap_sets": out}

    def _load_swap_sets(self, d, file_for, where) -> None:
        """The manifest's "swap_sets" (absent in older characters): a malformed list is a
        CharacterError; a damaged sample is skipped and recorded in `problems`."""
        if not isinstance(d, dict):
            raise CharacterError(f"{where}: 'swap_sets' must map a set name to its regions "
                                 "and samples")
        revision = self.revision
        for name, entry in d.items():
            if not isinstance(entry, dict) or not isinstance(entry.get("regions"), list) \
                    or not all(isinstance(r, str) for r in entry["regions"]):
                raise CharacterError(f"{where}: swap set {str(name)[:80]!r} needs a list of "
                                     "regions")
            try:
                swap = self.add_swap_set(name, entry["regions"])
            except CharacterError as err:
                raise CharacterError(f"{where}: {err}") from None
            for state, rel in _parse_sample_map(entry.get("samples", {}), self, where):
                if state[0] not in swap.regions:
                    self.problems.append(f"{where}: swap set {name!r} sample of region "
                                         f"{state[0]!r}, which it does not cover")
                    continue
                try:
                    path = file_for(rel)
                    swap.samples[state] = self._fit_to_rect(state[0], read_png_rgba(path), str(path))
                except CharacterError as err:
                    self.problems.append(str(err))
        self.revision = revision       # loading is not an edit

    # ---- files -------------------------------------------------------------------------
    def manifest(self) -> dict:
        samples: dict[str, dict[str, dict[str, str]]] = {}
        for (region, muscle, level) in sorted(self.samples):
            samples.setdefault(region, {}).setdefault(muscle_name(muscle), {})[str(level)] = \
                f"{SAMPLES_DIR}/{sample_filename(region, muscle, level)}"
        return {
            "format": FORMAT, "format_version": FORMAT_VERSION, "name": self.name,
            "template": {"regions": [{"name": r.name, "muscles": list(r.muscles),
                                      **({"combinations": [muscle_name(c) for c in r.combinations]}
                                         if r.combinations else {})} for r in self.regions]},
            "levels": self.levels, "neutral": NEUTRAL_FILE,
            "rects": {name: list(rect) for name, rect in self.rects.items()},
            "samples": samples,
            **self._swap_manifest(),
        }

    def save(self, path: str | Path | None = None) -> None:
        """Write the folder: images first, manifest last, each file atomically, so a reader
        sees the old manifest or the new one with all its samples present. Sample files no
        longer listed are removed after the manifest is in place."""
        folder = Path(path) if path is not None else self.path
        if folder is None:
            raise CharacterError(f"character {self.name!r} has no folder to save to")
        self.write_copy(folder)
        self.path = folder

    def write_copy(self, folder: str | Path) -> None:
        """Write the character into `folder` (as save does) without making it the character's
        folder: for recovery copies of a project with unsaved character edits."""
        folder = Path(folder)
        _refuse_links(folder)
        try:
            atomic_write_bytes(folder / NEUTRAL_FILE, png_bytes(self.neutral))
            wanted = set()
            for (region, muscle, level), img in self.samples.items():
                fname = sample_filename(region, muscle, level)
                wanted.add(fname)
                atomic_write_bytes(folder / SAMPLES_DIR / fname, png_bytes(img))
            swap_files = self.swap_images()
            for rel, img in swap_files.items():
                atomic_write_bytes(folder / rel, png_bytes(img))
            atomic_write_json(folder / MANIFEST, self.manifest())
            for stale in (folder / SAMPLES_DIR).glob("*.png"):
                if stale.name not in wanted and stale.is_file() and not stale.is_symlink():
                    stale.unlink()
            _drop_stale_swap_files(folder, set(swap_files))
        except OSError as err:
            raise CharacterError(f"{folder}: cannot save character ({err})") from None

    def files(self) -> tuple[dict, dict[str, bytes]]:
        """The manifest and the encoded files it names (relative name -> PNG bytes)."""
        files = {NEUTRAL_FILE: png_bytes(self.neutral)}
        for (region, muscle, level), img in self.samples.items():
            files[f"{SAMPLES_DIR}/{sample_filename(region, muscle, level)}"] = png_bytes(img)
        files.update({rel: png_bytes(img) for rel, img in self.swap_images().items()})
        return self.manifest(), files

    @classmethod
    def load(cls, path: str | Path) -> "Character":
        """Load and validate a character folder. A damaged or missing sample is skipped and
        recorded in `problems` (the rest loads); a bad manifest or neutral raises CharacterError."""
        folder = Path(path)
        manifest_path = folder / MANIFEST
        ch = cls.from_manifest(_read_manifest(manifest_path), lambda rel: folder / rel,
                               manifest_path)
        ch.path = folder
        return ch

    @classmethod
    def from_manifest(cls, d: dict, file_for, where: Path | str) -> "Character":
        """A character from its manifest ``d`` (already parsed); ``file_for(rel)`` is the file
        holding the manifest's relative name ``rel``. Errors name ``where``."""
        _check_header(d, where)
        regions, rects, levels = _parse_layout(d, where)
        neutral = read_png_rgba(file_for(_relative(d.get("neutral", NEUTRAL_FILE), where, "neutral")))
        ch = cls(name=d["name"], regions=regions, neutral=neutral, rects=rects, levels=levels)
        try:
            ch.validate_layout()
        except CharacterError as err:
            raise CharacterError(f"{where}: {err}") from None
        for state, rel in _parse_sample_map(d.get("samples", {}), ch, where):
            try:
                path = file_for(rel)
                img = read_png_rgba(path)
                ch.samples[state] = ch._fit_to_rect(state[0], img, str(path))
            except CharacterError as err:
                ch.problems.append(str(err))
        ch._load_swap_sets(d.get("swap_sets", {}), file_for, where)
        return ch


class SwapSetView:
    """A swap set seen as a character: the set's CRs (`regions`, `states`), its own samples
    (`samples`, `set_sample`, `clear_sample`); everything else (neutral, rects, levels, name,
    revision, set_neutral, set_rect...) is the character's. Editors written for a character
    (the Character page's grid, paint strokes, imports, undo commands) edit a set through it."""

    def __init__(self, base: Character, swap: SwapSet):
        self.base, self.swap = base, swap

    def __getattr__(self, attr):
        return getattr(self.base, attr)

    @property
    def samples(self) -> dict[State, np.ndarray]:
        return self.swap.samples

    @property
    def regions(self) -> list[CharacterRegion]:
        return [r for r in self.base.regions if r.name in self.swap.regions]

    def states(self, region: str | None = None) -> list[State]:
        if region is not None and region not in self.swap.regions:
            return []
        return [s for s in self.base.states(region) if s[0] in self.swap.regions]

    def has_sample(self, region: str, muscle: int, level: int) -> bool:
        return (region, muscle, level) in self.swap.samples

    def fill_count(self, region: str) -> tuple[int, int]:
        states = self.states(region)
        return sum(s in self.swap.samples for s in states), len(states)

    def set_sample(self, region: str, muscle: int, level: int, image: np.ndarray) -> None:
        self.base.set_swap_sample(self.swap.name, region, muscle, level, image)

    def clear_sample(self, region: str, muscle: int, level: int) -> np.ndarray | None:
        return self.base.clear_swap_sample(self.swap.name, region, muscle, level)


def _drop_stale_swap_files(folder: Path, wanted: set[str]) -> None:
    """Swap-set PNGs the manifest no longer names (a cleared sample, a removed or renamed set)."""
    root = folder / SWAPS_DIR
    if root.is_symlink() or not root.is_dir():
        return
    for sub in root.iterdir():
        if sub.is_symlink() or not sub.is_dir():
            continue
        for stale in sub.glob("*.png"):
            if f"{SWAPS_DIR}/{sub.name}/{stale.name}" not in wanted and stale.is_file() \
                    and not stale.is_symlink():
                stale.unlink()
        if not any(sub.iterdir()):
            sub.rmdir()


MAX_MANIFEST_BYTES = 16 * 1024 * 1024


def _fit_samples(samples: dict, region: str, rect) -> None:
    """A resized CR rectangle: its samples cut or padded (transparent) to the new size, kept
    at the top-left."""
    w, h = rect[2:]
    for state, img in list(samples.items()):
        if state[0] == region and img.shape[:2] != (h, w):
            fitted = np.zeros((h, w, 4), np.uint8)
            ch, cw = min(h, img.shape[0]), min(w, img.shape[1])
            fitted[:ch, :cw] = img[:ch, :cw]
            samples[state] = fitted


def _refuse_links(folder: Path) -> None:
    """A standalone character folder is written only through real folders and files: a link
    (or special file) there would make a save write or delete outside it."""
    for path in [folder, folder / SAMPLES_DIR, folder / MANIFEST, folder / NEUTRAL_FILE,
                 *((folder / SAMPLES_DIR).glob("*") if (folder / SAMPLES_DIR).is_dir()
                   and not (folder / SAMPLES_DIR).is_symlink() else [])]:
        if path.is_symlink() or (path.exists() and not (path.is_dir() or path.is_file())):
            raise CharacterError(f"{path}: is a symbolic link or a special file; a character "
                                 "is not written through links (nothing was written)")
    swaps = folder / SWAPS_DIR
    for path in [swaps, *(swaps.glob("*") if swaps.is_dir() and not swaps.is_symlink() else [])]:
        if path.is_symlink() or (path.exists() and not path.is_dir()):
            raise CharacterError(f"{path}: is a symbolic link or not a folder; a character "
                                 "is not written through links (nothing was written)")


def _read_manifest(path: Path) -> dict:
    if path.is_symlink():
        raise CharacterError(f"{path}: is a symbolic link; not followed")
    if not path.exists():
        raise CharacterError(f"{path}: not a character folder (no {MANIFEST})")
    # The project's bounded reader: size, depth, huge numbers and NaN refused in one line.
    d = read_json(path, CharacterError, "a character manifest", max_bytes=MAX_MANIFEST_BYTES)
    _check_header(d, path)
    return d


def _check_header(d, path) -> None:
    if not isinstance(d, dict) or d.get("format") != FORMAT:
        raise CharacterError(f"{path}: not a {FORMAT} manifest")
    version = d.get("format_version")
    if not isinstance(version, int) or version < 1:
        raise CharacterError(f"{path}: bad format_version {version!r}")
    if version > FORMAT_VERSION:
        raise CharacterError(f"{path}: format_version {version} is newer than this program ({FORMAT_VERSION})")
    if not isinstance(d.get("name"), str) or not d["name"]:
        raise CharacterError(f"{path}: missing character name")


def _parse_layout(d: dict, path: Path) -> tuple[list[CharacterRegion], dict[str, Rect], int]:
    try:
        regions = [CharacterRegion(str(r["name"]), tuple(int(m) for m in r["muscles"]),
                                   tuple(parse_combination(c) for c in r.get("combinations", [])))
                   for r in d["template"]["regions"]]
        rects = {}
        for name, rect in d["rects"].items():
            if len(rect) != 4:
                raise ValueError(f"rectangle of {name!r} needs [x, y, w, h]")
            rects[str(name)] = tuple(int(v) for v in rect)
        levels = d.get("levels", DEFAULT_LEVELS)
        if type(levels) is not int or not 1 <= levels <= MAX_LEVELS:
            raise ValueError(f"levels must be a whole number 1..{MAX_LEVELS}, "
                             f"got {str(levels)[:40]}")
    except (KeyError, TypeError, ValueError, AttributeError, OverflowError) as err:
        raise CharacterError(f"{path}: malformed template/rects ({str(err)[:200]})") from None
    return regions, rects, levels


def _relative(rel, path: Path, what: str) -> str:
    """A file named in the manifest: a relative path that stays inside the folder."""
    if not isinstance(rel, str) or not rel or "\x00" in rel or "\\" in rel \
            or Path(rel).is_absolute() or ".." in Path(rel).parts or len(rel) > 255:
        raise CharacterError(f"{path}: {what} must be a relative file inside the folder, "
                             f"got {str(rel)[:80]!r}")
    return rel


def _parse_sample_map(samples, ch: Character, path: Path):
    if not isinstance(samples, dict):
        raise CharacterError(f"{path}: 'samples' must map region -> muscle name -> level -> file")
    for region, by_muscle in samples.items():
        for name_of_muscle, by_level in (by_muscle or {}).items() if isinstance(by_muscle, dict) else ():
            for level, rel in (by_level or {}).items() if isinstance(by_level, dict) else ():
                where = f"{path}: sample {region}/{name_of_muscle}/{level}"
                try:
                    state = (region, muscle_id_of_name(name_of_muscle), int(level))
                    ch._check_state(*state)
                    yield state, _relative(rel, path, f"sample {region}/{name_of_muscle}/{level}")
                except (KeyError, ValueError, OverflowError):
                    ch.problems.append(f"{where}: unknown muscle or level")
                except CharacterError as err:
                    ch.problems.append(f"{where}: {err}")


def scaled_template_rects(template, width: int, height: int) -> dict[str, Rect]:
    """Each CR polygon's bounding box, scaled from the template frame to a width x height drawing:
    the one mapping of CRs from the analysis frame onto a drawing of any resolution (new
    characters, imported neutral drawings, the rect editor's reset)."""
    tw, th = template.frame_size
    sx, sy = width / tw, height / th
    rects = {}
    for r in template.regions:
        poly = np.asarray(r.polygon, dtype=np.float64)
        x0, y0 = np.floor(poly.min(axis=0) * (sx, sy)).astype(int)
        x1, y1 = np.ceil(poly.max(axis=0) * (sx, sy)).astype(int)
        x0, y0 = max(0, x0), max(0, y0)
        x1, y1 = min(width, x1), min(height, y1)
        rects[r.name] = (int(x0), int(y0), int(max(1, x1 - x0)), int(max(1, y1 - y0)))
    return rects


DEFAULT_DRAWING_HEIGHT = 1024          # New ▸ Blank: the artist's canvas, not the analysis frame
MIN_DRAWING_SIDE, MAX_DRAWING_SIDE = 64, 16384


def default_drawing_size(template, height: int = DEFAULT_DRAWING_HEIGHT) -> tuple[int, int]:
    """(width, height) of a new drawing `height` px high with the template frame's aspect."""
    tw, th = template.frame_size
    return max(1, int(round(height * tw / th))), int(height)


def check_drawing_size(width, height) -> tuple[int, int]:
    """The size as ints, or CharacterError naming what is wrong with it."""
    try:
        w, h = int(width), int(height)
    except (TypeError, ValueError, OverflowError):
        raise CharacterError(f"drawing size {width!r} x {height!r} is not two whole numbers") from None
    if not (MIN_DRAWING_SIDE <= w <= MAX_DRAWING_SIDE and MIN_DRAWING_SIDE <= h <= MAX_DRAWING_SIDE):
        raise CharacterError(f"drawing size {w}x{h}: each side must be {MIN_DRAWING_SIDE}.."
                             f"{MAX_DRAWING_SIDE} px")
    if w * h > MAX_PIXELS:
        raise CharacterError(f"drawing size {w}x{h} is more than {MAX_PIXELS // (1024 * 1024)} "
                             "Mpixel")
    return w, h


def blank_drawing(width: int, height: int, colour: tuple[int, int, int] = (255, 255, 255)) -> np.ndarray:
    """A transparent RGBA drawing (colour `colour` where it is painted at zero alpha): whatever
    is not painted is surround, which an export's background fills."""
    w, h = check_drawing_size(width, height)
    blank = np.zeros((h, w, 4), np.uint8)
    blank[:, :, :3] = colour
    return blank


def resolve_character(name_or_dir: str | Path, project=None) -> Path:
    """Find a character folder: a path to one, else NAME under the project's characters/ folder,
    else a bundled character in characters/. CharacterError listing the places looked in."""
    candidates = [Path(name_or_dir)]
    if project is not None and getattr(project, "path", None) is not None:
        candidates.append(Path(project.path) / "characters" / str(name_or_dir))
    candidates.append(BUNDLED_DIR / str(name_or_dir))
    for c in candidates:
        if (c / MANIFEST).is_file():
            return c
    raise CharacterError(f"character {str(name_or_dir)!r} not found (looked in: "
                         + ", ".join(str(c) for c in candidates) + ")")


def load_character(name_or_dir: str | Path, project=None) -> Character:
    """A character of ``project`` by name (its in-memory sub-document), else a folder or a
    bundled character (see resolve_character)."""
    if project is not None and hasattr(project, "character_names") \
            and str(name_or_dir) in project.character_names():
        return project.character(str(name_or_dir))
    return Character.load(resolve_character(name_or_dir, project))


def bundled_characters() -> list[str]:
    return sorted(p.parent.name for p in BUNDLED_DIR.glob(f"*/{MANIFEST}"))
