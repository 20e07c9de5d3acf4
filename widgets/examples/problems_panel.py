"""ProblemsPanel example: two problems of a labelling; a click prints its row.

    python -m widgets.examples.problems_panel [--screenshot OUT.png]
"""
from widgets.common import run_example
from widgets.problems_panel import ProblemsPanel


def build() -> ProblemsPanel:
    panel = ProblemsPanel()
    panel.show_problems(["frame 212: smile has 5 takes (6 expected)",
                         "frame 480: this take moves like frown, not like brow_raise"])
    panel.problem_clicked.connect(lambda row: print("problem", row))
    panel.resize(360, 160)
    return panel


if __name__ == "__main__":
    raise SystemExit(run_example(build, "ProblemsPanel example"))
