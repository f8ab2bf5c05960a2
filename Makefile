# SPDX-License-Identifier: LGPL-2.1-or-later
# FuzzyMesh: the README's commands. Each target does its own set-up (idempotent).
PY := /usr/bin/python3
export QTWEBENGINE_DISABLE_SANDBOX := 1

.PHONY: setup demo test test-core test-freecad1 demo-freecad1 bench build clean gui-images

setup:
	@bash scripts/setup.sh

build:
	@$(PY) -m freecad_fuzzymesh.core.native

demo: setup
	@$(PY) examples/demo.py

test: setup
	@$(PY) -m pytest tests -q -p no:cacheprovider

# The FreeCAD 1.x line: a Debian 13 chroot (FREECAD_SUITE=unstable: Debian unstable), built
# once under ~/.cache/fuzzymesh, the working tree copied in, the same target run there.
test-freecad1:
	@bash scripts/freecad1.sh test

demo-freecad1:
	@bash scripts/freecad1.sh demo

test-core:
	@$(PY) -m pytest tests/core -q -p no:cacheprovider

# the screenshots of docs/gui.md and the README: the GUI test's scenario, writing into docs/img
gui-images: setup
	@FUZZYMESH_GUI_SHOTS=$(CURDIR)/docs/img $(PY) -m pytest tests/gui/test_workbench_gui.py tests/gui/test_adapt_gui.py -q -p no:cacheprovider

bench: setup
	@for b in bench/bench_*.py; do echo "== $$b"; $(PY) $$b || exit 1; done

clean:
	rm -rf freecad_fuzzymesh/core/native/_build out
