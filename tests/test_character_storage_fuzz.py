"""Character files fuzzed (hypothesis): whatever character.json holds, loading ends in a
character or one CharacterError — never another exception, never a hang."""
from __future__ import annotations

import json
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from model.character import Character
from model.errors import CharacterError
from model.regions import load_default_template
from tests.test_storage_fuzz import JSON_VALUES, _mutated_json


def _valid_folder(folder: Path) -> dict:
    template = load_default_template()
    character = Character.new("fuzz", template, np.full((60, 80, 3), 90, np.uint8))
    for region, muscle, level in character.states()[:6]:
        _, _, w, h = character.rects[region]
        character.set_sample(region, muscle, level, np.full((h, w, 4), 7, np.uint8))
    character.save(folder)
    return json.loads((folder / "character.json").read_text())


def fuzz_characters(n_examples: int) -> tuple[int, int]:
    outcomes = {"loaded": 0, "refused": 0}
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "ch"
        manifest = _valid_folder(folder)

        @settings(max_examples=n_examples, deadline=None, database=None,
                  suppress_health_check=list(HealthCheck))
        @given(data=st.data())
        def check(data):
            kind = data.draw(st.sampled_from(["mutate", "mutate", "mutate", "any", "bytes"]))
            if kind == "mutate":
                raw = _mutated_json(manifest, data)
            elif kind == "any":
                raw = json.dumps(data.draw(JSON_VALUES), allow_nan=True).encode()
            else:
                raw = data.draw(st.binary(max_size=200))
            (folder / "character.json").write_bytes(raw)
            try:
                character = Character.load(folder)
            except CharacterError as err:
                assert "\n" not in str(err) and len(str(err)) < 2000
                outcomes["refused"] += 1
                return
            assert character.levels <= 64 and len(character.states()) <= 16 * 64 * 64
            outcomes["loaded"] += 1

        check()
    return outcomes["loaded"], outcomes["refused"]


def test_fuzzed_character_files_load_or_raise_one_character_error():
    loaded, refused = fuzz_characters(300)
    assert loaded + refused >= 290 and refused > 0 and loaded > 0


@pytest.mark.slow
@pytest.mark.timeout(1800)
def test_ten_thousand_fuzzed_character_files():
    loaded, refused = fuzz_characters(10_000)
    assert loaded + refused >= 9_900
    print(f"10000 fuzzed character.json files: {loaded} loaded, {refused} refused with one "
          "CharacterError line")


def test_a_huge_number_in_the_manifest_is_one_character_error(tmp_path):
    # Found by the 10,000-case fuzz: a 5,001-digit integer raised ValueError from json.
    folder = tmp_path / "ch"
    manifest = _valid_folder(folder)
    text = json.dumps(manifest).replace('"levels": ', '"levels": ' + "9" * 5001 + ', "x": ', 1)
    (folder / "character.json").write_text(text)
    with pytest.raises(CharacterError, match="number"):
        Character.load(folder)
