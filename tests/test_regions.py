"""CR masks, template validation and files, difference images, ROI merging."""
import json

import numpy as np
import pytest

from model.errors import RegionError
from model.regions import Region, Template, difference_image, load_default_template, merge_rois

SIZE = (320, 240)


def square(name, x0, y0, x1, y1, muscles=(0,)):
    return Region(name, muscles, [[x0, y0], [x1, y0], [x1, y1], [x0, y1]])


def test_mask_bbox_and_pixel_index_agree():
    r = square("A", 10, 20, 29, 49)
    mask = r.mask(SIZE)
    assert mask.shape == (240, 320) and mask.dtype == bool
    assert r.bbox(SIZE) == (10, 20, 30, 50)  # fillPoly includes the vertices; bbox is exclusive
    index = r.pixel_index(SIZE)
    assert index.dtype == np.int64 and np.all(np.diff(index) > 0)  # raster order
    assert index.size == mask.sum() == 20 * 30
    assert np.array_equal(np.flatnonzero(mask), index)


def test_feather_is_one_inside_and_falls_to_zero_at_the_edge():
    r = square("A", 50, 50, 149, 149)
    f = r.feather(SIZE, width=10)
    assert f.dtype == np.float32
    assert f[100, 100] == 1.0 and f[0, 0] == 0.0
    row = f[100, 50:70]
    assert 0 < row[0] < 0.2 and row[-1] == 1.0 and np.all(np.diff(row) >= 0)
    assert f[~r.mask(SIZE)].max() == 0.0


def test_default_template_loads_and_round_trips(tmp_path):
    t = load_default_template()
    assert t.names() == [f"CR{i}" for i in range(9)]
    assert sorted(m for r in t.regions for m in r.muscles) == list(range(16))
    t.save(tmp_path / "regions.json")
    again = Template.load(tmp_path / "regions.json")
    assert again.to_dict() == t.to_dict()


@pytest.mark.parametrize("region, message", [
    ({"name": "CR5", "muscles": [9], "polygon": [[300, 10], [330, 10], [330, 40]]},
     "region CR5: polygon vertex (330, 10) is outside the 320x240 frame"),
    ({"name": "CR5", "muscles": [9], "polygon": [[1, 1], [5, 5]]},
     "region CR5: polygon has 2 vertices, needs at least 3"),
    ({"name": "CR5", "muscles": [16], "polygon": [[1, 1], [9, 1], [9, 9]]},
     "region CR5: unknown muscle id 16"),
    ({"name": "CR5", "muscles": [9, 10], "polygon": [[1, 1], [9, 1], [9, 9]]},
     "region CR5: muscles 9, 10 are all exercised by gesture smile"),
])
def test_bad_region_names_the_region(region, message):
    with pytest.raises(RegionError, match=message.replace("(", r"\(").replace(")", r"\)")):
        Template.from_dict({"frame_size": [320, 240], "regions": [region]})


def test_duplicate_names_and_shared_muscles_are_reported():
    poly = [[1, 1], [9, 1], [9, 9]]
    d = {"frame_size": [320, 240], "regions": [
        {"name": "A", "muscles": [9], "polygon": poly},
        {"name": "A", "muscles": [11], "polygon": poly},
        {"name": "B", "muscles": [9], "polygon": poly}]}
    with pytest.raises(RegionError) as err:
        Template.from_dict(d, source="t.json")
    text = str(err.value)
    assert text.startswith("t.json: ")
    assert "region A: the name is used by more than one region" in text
    assert "region B: muscle 9 (zygomatic_left) is already in region A" in text


def test_bad_json_file_names_the_file(tmp_path):
    p = tmp_path / "regions.json"
    p.write_text("{not json")
    with pytest.raises(RegionError, match="regions.json: not valid JSON"):
        Template.load(p)
    p.write_text(json.dumps({"frame_size": [320], "regions": []}))
    with pytest.raises(RegionError, match="frame_size must be"):
        Template.load(p)


def test_difference_image_raw_and_laplacian():
    neutral = np.zeros((40, 40), np.uint8)
    apex = neutral.copy()
    apex[20, 20] = 100
    raw = difference_image(neutral, apex, laplacian=False)
    assert raw.dtype == np.float32 and raw[20, 20] == 100 and raw.sum() == 100
    lap = difference_image(neutral, apex, laplacian=True, ksize=1)
    assert lap[20, 20] == -400 and lap[20, 21] == 100
    assert abs(lap.sum()) < 1e-3  # a Laplacian has no DC response


def test_merge_rois_merges_overlapping_and_keeps_the_rest():
    a = square("smile_l", 10, 10, 40, 40, muscles=(9,))
    b = square("pinch_l", 30, 30, 60, 60, muscles=(11,))
    c = square("frown_l", 55, 55, 70, 90, muscles=(13,))   # touches b: transitively merged
    d = square("chin", 200, 200, 230, 230, muscles=(15,))
    merged = merge_rois([a, b, c, d])
    assert [r.name for r in merged] == ["smile_l", "chin"]
    cr = merged[0]
    assert cr.muscles == (9, 11, 13)
    union = a.mask(SIZE) | b.mask(SIZE) | c.mask(SIZE)
    assert np.all(cr.mask(SIZE)[union])  # the hull covers every merged ROI
    assert merged[1] is d
