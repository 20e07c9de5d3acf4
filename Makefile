# Two commands for a newcomer: `make demo` and `make test`.
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed-stamp

.PHONY: demo test test-slow bench lint screenshots clean-venv bytecode

# (Re)install only when the project's requirements change; fast when done.
$(STAMP): pyproject.toml
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	@$(PY) -m pip install --quiet --upgrade pip
	@$(PY) -m pip install --quiet -e '.[test]'
	@touch $(STAMP)

# The project's own bytecode, compiled ahead: a headless command then starts without compiling
# its modules (~0.12 s of `coart analyze`'s start-up), even where PYTHONDONTWRITEBYTECODE is set.
# Up-to-date files are only checked, so this is quick on every run.
bytecode: $(STAMP)
	@$(PY) -m compileall -q app model widgets characters >/dev/null

demo: bytecode
	@$(VENV)/bin/coart --demo

test: bytecode
	QT_QPA_PLATFORM=offscreen $(PY) -m pytest -q -m "not slow"

test-slow: bytecode
	QT_QPA_PLATFORM=offscreen $(PY) -m pytest -q -m slow

bench: bytecode
	@$(VENV)/bin/coart bench

lint: bytecode
	@$(VENV)/bin/lint-imports

clean-venv:
	rm -rf $(VENV)

# The README's pictures: each page of the demo project, rendered offscreen at the window's
# default size and at a laptop's and a desktop's, plus the start screen (no project).
screenshots: bytecode
	@mkdir -p docs/screenshots
	@for page in capture regions labels train character perform; do \
		QT_QPA_PLATFORM=offscreen $(VENV)/bin/coart --demo --page $$page \
			--screenshot docs/screenshots/$$page.png || exit 1; \
		for size in 1280x800 1920x1080; do \
			QT_QPA_PLATFORM=offscreen $(VENV)/bin/coart --demo --page $$page --size $$size \
				--screenshot docs/screenshots/$${page}_$$size.png || exit 1; done; done
	@for size in 1280x800 1920x1080; do \
		QT_QPA_PLATFORM=offscreen $(VENV)/bin/coart --page start --size $$size \
			--screenshot docs/screenshots/start_$$size.png || exit 1; done
