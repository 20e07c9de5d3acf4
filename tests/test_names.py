"""Names (regions, muscles, characters, takes) are identifiers at every entry: the model's one
rule (model.names), regions.json, labels.json overrides, takes, the CLI and the GUI rename."""
from __future__ import annotations

import json

import numpy as np
import pytest

from model.catalogue import MUSCLES
from model.errors import LabelError, RegionError
from model.labels import Labels
from model.names import MAX_NAME_LENGTH, InvalidNameError, check_name, is_valid_name
from model.regions import Template, load_default_template
from model.takes import Take, TakeError, TakeInfo
from tests.test_cli import assert_one_line_error, coart

BAD_NAMES = ["../../../../escape/CR0", "/abs/CR0", "a/b", "a\\b", "CR\n0", "   ", "", " CR0",
             ".hidden", "..", ".", "-rf", "x" * (MAX_NAME_LENGTH + 1), "CON", "nul", "Com1.txt",
             "lpt9", "CR0.", "naïve", "CR 0", "a\x00b", "tab\there"]
GOOD_NAMES = ["CR0", "mouth_left", "brow-center", "v1.2", "_x", "x" * MAX_NAME_LENGTH, "CONSOLE",
              "0"]


@pytest.mark.parametrize("name", BAD_NAMES)
def test_bad_names_are_refused(name):
    assert not is_valid_name(name)
    with pytest.raises(InvalidNameError) as err:
        check_name("region", name)
    assert "\n" not in str(err.value) and "region name" in str(err.value)


@pytest.mark.parametrize("name", GOOD_NAMES)
def test_good_names_pass(name):
    assert check_name("take", name) == name


def test_catalogue_muscle_names_are_valid():
    for m in MUSCLES:
        check_name("muscle", m.name)


def template_named(name: str) -> dict:
    d = load_default_template().to_dict()
    d["regions"][0]["name"] = name
    return d


@pytest.mark.parametrize("name", BAD_NAMES)
def test_regions_json_refuses_bad_names(name):
    with pytest.raises(RegionError):
        Template.from_dict(template_named(name))


def test_template_problems_and_gui_rename_use_the_rule():
    template = load_default_template()
    template.regions[0].name = "../x"
    assert any("region name '../x'" in p for p in template.problems())
    good = load_default_template()
    with pytest.raises(RegionError, match="starts with a dot"):
        good.renamed("CR0", "../x")
    with pytest.raises(RegionError, match="taken"):
        good.renamed("CR0", "CR1")
    renamed = good.renamed("CR0", "forehead")
    assert renamed.names()[0] == "forehead" and good.names()[0] == "CR0"


def test_labels_overrides_refuse_bad_names():
    with pytest.raises(LabelError, match="region name"):
        Labels.from_dict({"segments": [{"gesture": "smile", "phase": "apex", "start": 0, "end": 1,
                                        "regions": ["../../x"]}]})


def test_take_names_are_checked_on_record_and_load():
    with pytest.raises(TakeError, match="take name"):
        Take("../t", np.zeros((1, 16)), ("CR0",), np.zeros((1, 1)), np.zeros(1), 30.0)
    record = {"id": "abc123", "name": "x\ny", "frames": 1, "fps": 30.0, "regions": ["CR0"],
              "has_frames": False}
    with pytest.raises(Exception, match="take name"):
        TakeInfo.from_dict(record, "takes[0]")
    record.update(name="ok", regions=["../CR0"])
    with pytest.raises(Exception, match="region name"):
        TakeInfo.from_dict(record, "takes[0]")


def test_cli_refuses_bad_names_in_one_line(tmp_path):
    regions = tmp_path / "regions.json"
    regions.write_text(json.dumps(template_named("../../../../escape/CR0")))
    out = coart("new", tmp_path / "p.coart", "--video", tmp_path / "v.mp4", "--regions", regions)
    assert_one_line_error(out, "region name")
    assert not (tmp_path / "p.coart").exists() and not (tmp_path.parent / "escape").exists()
    for argv, needle in ((["populate", tmp_path / "p.coart", "--character", "../../evil"], "character name"),
                         (["populate", tmp_path / "p.coart", "--character", "a\nb"], "character name"),
                         (["train", tmp_path / "p.coart", "--region", "/etc/x"], "region name"),
                         (["render", tmp_path / "p.coart", "--states", "s.csv", "--character",
                           "../no-such/evil", "--out", tmp_path / "x.gif"], "character name")):
        out = coart(*argv)
        assert out.returncode == 2, argv
        assert_one_line_error(out, needle)
