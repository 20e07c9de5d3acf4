"""The Project's template rule with combinations (pseudo-muscles), without Qt: adding or
removing a combination changes what that CR's model classifies, so that model (only) is dropped;
a snapshot restores both."""
from __future__ import annotations

from model.catalogue import pseudo_id
from model.editing import copy_template, same_region
from tests.regions_labels_helpers import make_project

WIDE_SMILE = pseudo_id((9, 11))   # zygomatic_left + risorius_left, both in CR5


def with_wide_smile(template):
    edited = copy_template(template)
    edited.region("CR5").combinations = (WIDE_SMILE,)
    return edited


def test_a_combination_is_a_change_of_its_cr_only(tmp_path):
    project = make_project(tmp_path)
    edited = with_wide_smile(project.template)
    assert not same_region(project.template.region("CR5"), edited.region("CR5"))
    assert same_region(project.template.region("CR6"), edited.region("CR6"))


def test_adding_a_combination_drops_that_crs_model_and_a_snapshot_restores(tmp_path):
    project = make_project(tmp_path)
    cr5, cr6 = object(), object()      # stand for trained RegionModels: only identity matters
    project.models.update({"CR5": cr5, "CR6": cr6})
    before = project.snapshot("template", "models", "labels")
    edited = with_wide_smile(project.template)
    assert project.models_dropped_by(edited) == ["CR5"]
    assert project.replace_template(edited) == ["CR5"]
    assert project.template.region("CR5").combinations == (WIDE_SMILE,)
    assert project.models == {"CR6": cr6}
    project.restore(before)
    assert project.template.region("CR5").combinations == ()
    assert project.models["CR5"] is cr5 and project.models["CR6"] is cr6


def test_removing_a_combination_drops_the_model_trained_with_it(tmp_path):
    project = make_project(tmp_path)
    project.replace_template(with_wide_smile(project.template))
    project.models["CR5"] = object()
    plain = copy_template(project.template)
    plain.region("CR5").combinations = ()
    assert project.replace_template(plain) == ["CR5"]
    assert "CR5" not in project.models


def test_a_rename_keeps_the_model_and_the_combination(tmp_path):
    project = make_project(tmp_path)
    project.replace_template(with_wide_smile(project.template))
    trained = project.models["CR5"] = object()
    renamed = project.template.renamed("CR5", "mouth_l")
    assert project.replace_template(renamed, {"CR5": "mouth_l"}) == []
    assert project.models["mouth_l"] is trained
    assert project.template.region("mouth_l").combinations == (WIDE_SMILE,)


def test_find_problems_names_a_combination_without_takes(tmp_path):
    # The rule lives in the model, so the CLI and scripts see it as the Labels page does.
    from model.segmentation import find_problems
    project = make_project(tmp_path)
    template = with_wide_smile(project.template)
    n_frames = max(s.end for s in project.labels.segments) + 10
    messages = [p.message for p in find_problems(project.labels, n_frames, template)]
    assert "combination smile+cheek_pinch has no take (no positive segment)" in messages
    assert not any("combination" in m for m in
                   (p.message for p in find_problems(project.labels, n_frames, project.template)))
