"""Character folders: round trip, validation, damaged samples, GUI mutators."""
import json

import numpy as np
import pytest

from model.character import Character, level_centre, level_of, load_character, sample_filename
from model.errors import CharacterError
from model.regions import load_default_template


@pytest.fixture
def template():
    return load_default_template()


def make_character(template, size=(160, 120), fill=((("CR5", 9, 2)),)):
    w, h = size
    ch = Character.new("test", template, np.full((h, w, 3), 200, np.uint8))
    for region, muscle, level in fill:
        rw, rh = ch.rects[region][2:]
        ch.set_sample(region, muscle, level, np.full((rh, rw, 4), 40 * level, np.uint8))
    return ch


def test_level_boundaries():
    assert [level_of(v, 4) for v in (0.0, 0.01, 0.25, 0.2501, 0.5, 0.75, 0.76, 1.0)] == [0, 1, 1, 2, 2, 3, 4, 4]
    assert level_centre(1, 4) == 0.125 and level_centre(4, 4) == 0.875


def test_round_trip(tmp_path, template):
    ch = make_character(template, fill=[("CR5", 9, 2), ("CR3", 6, 4), ("CR8", 15, 1)])
    ch.save(tmp_path / "c")
    back = Character.load(tmp_path / "c")
    assert back.problems == []
    assert back.size == (160, 120) and back.levels == 4
    assert set(back.samples) == set(ch.samples)
    for s, img in ch.samples.items():
        np.testing.assert_array_equal(back.samples[s], img)
    manifest = json.loads((tmp_path / "c" / "character.json").read_text())
    assert manifest["format"] == "coart-character" and manifest["format_version"] == 1
    assert manifest["samples"]["CR5"]["zygomatic_left"]["2"] == "samples/CR5_zygomatic_left_2.png"
    assert back.fits(template) == []


def test_rects_scale_with_the_drawing(template):
    ch = make_character(template, size=(640, 480), fill=[])
    x0, y0, x1, y1 = template.region("CR5").bbox(template.frame_size)
    x, y, w, h = ch.rects["CR5"]
    assert abs(x - 2 * x0) <= 2 and abs(y - 2 * y0) <= 2 and abs(w - 2 * (x1 - x0)) <= 3


def test_damaged_sample_is_flagged_and_rest_loads(tmp_path, template):
    ch = make_character(template, fill=[("CR5", 9, 2), ("CR3", 6, 4)])
    ch.save(tmp_path / "c")
    (tmp_path / "c" / "samples" / sample_filename("CR3", 6, 4)).write_bytes(b"\x89PNG garbage")
    back = Character.load(tmp_path / "c")
    assert set(back.samples) == {("CR5", 9, 2)}
    assert len(back.problems) == 1 and "CR3_palpebral_left_4.png" in back.problems[0]


def test_missing_manifest_and_neutral_name_the_file(tmp_path, template):
    with pytest.raises(CharacterError, match="character.json"):
        Character.load(tmp_path)
    ch = make_character(template, fill=[])
    ch.save(tmp_path / "c")
    (tmp_path / "c" / "neutral.png").write_bytes(b"nope")
    with pytest.raises(CharacterError, match="neutral.png"):
        Character.load(tmp_path / "c")


def test_bad_manifest_rejected(tmp_path, template):
    ch = make_character(template, fill=[])
    ch.save(tmp_path / "c")
    path = tmp_path / "c" / "character.json"
    d = json.loads(path.read_text())
    d["format_version"] = 99
    path.write_text(json.dumps(d))
    with pytest.raises(CharacterError, match="newer"):
        Character.load(tmp_path / "c")
    d["format_version"] = 1
    d["rects"]["CR5"] = [150, 100, 50, 50]
    path.write_text(json.dumps(d))
    with pytest.raises(CharacterError, match="CR5.*outside"):
        Character.load(tmp_path / "c")
    d["rects"]["CR5"] = [10, 10, 5, 5]
    d["neutral"] = "../../etc/passwd"
    path.write_text(json.dumps(d))
    with pytest.raises(CharacterError, match="relative file inside"):
        Character.load(tmp_path / "c")


def test_mutators(tmp_path, template):
    ch = make_character(template, fill=[])
    assert ch.fill_count("CR5") == (0, 12)
    rev = ch.revision
    ch.set_sample("CR5", 13, 3, np.zeros((120, 160, 4), np.uint8))   # whole canvas -> cut
    assert ch.samples[("CR5", 13, 3)].shape[:2] == ch.rects["CR5"][2:][::-1]
    assert ch.fill_count("CR5") == (1, 12) and ch.revision > rev
    with pytest.raises(CharacterError, match="muscle 0"):
        ch.set_sample("CR5", 0, 1, np.zeros((5, 5, 4), np.uint8))
    with pytest.raises(CharacterError, match="size"):
        ch.set_sample("CR5", 9, 1, np.zeros((5, 5, 4), np.uint8))
    assert len(ch.states()) == 16 * 4 and ("CR8", 15, 4) in ch.states()
    old = ch.clear_sample("CR5", 13, 3)
    assert old is not None and ch.fill_count("CR5") == (0, 12)
    ch.set_sample("CR5", 9, 1, np.zeros(ch.rects["CR5"][2:][::-1] + (4,), np.uint8))
    ch.rename("other")
    copy = ch.duplicate("copy", tmp_path / "copy")
    assert copy.name == "copy" and ch.name == "other"
    assert load_character(tmp_path / "copy").samples.keys() == ch.samples.keys()
    ch.save(tmp_path / "o")
    ch.clear_sample("CR5", 9, 1)
    ch.save(tmp_path / "o")
    assert list((tmp_path / "o" / "samples").glob("*.png")) == []


def test_template_mismatch_is_reported(template):
    ch = make_character(template, fill=[])
    ch.regions[5] = type(ch.regions[5])("CR5", (9,))
    assert any("CR5" in p for p in ch.fits(template))
    with pytest.raises(CharacterError, match="CR5"):
        ch.check_fits(template)


def test_unknown_character_lists_places():
    with pytest.raises(CharacterError, match="not found"):
        load_character("no-such-character-here")


def test_a_standalone_save_never_writes_or_deletes_through_a_linked_samples_folder(tmp_path):
    import numpy as np
    import pytest
    from model.character import Character
    from model.errors import CharacterError
    from model.regions import load_default_template
    outside = tmp_path / "outside"
    outside.mkdir()
    (outside / "CR0_frontalis_left_1.png").write_bytes(b"the artist's")
    character = Character.new("c", load_default_template(), np.zeros((24, 32, 3), np.uint8))
    folder = tmp_path / "c"
    folder.mkdir()
    (folder / "samples").symlink_to(outside, target_is_directory=True)
    with pytest.raises(CharacterError, match="symbolic link"):
        character.save(folder)
    assert (outside / "CR0_frontalis_left_1.png").read_bytes() == b"the artist's"
