# heartkit: every target sets itself up from scratch (creates .venv when missing).
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
export VTK_DEFAULT_OPENGL_WINDOW := vtkEGLRenderWindow
export PYVISTA_OFF_SCREEN := true
export MPLBACKEND := Agg

.PHONY: demo study test test-kernels lab install clean bench course course-ci

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e ".[dev]"
	touch $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	$(BIN)/heartkit demo --out runs/demo --resume

study: $(STAMP)
	$(BIN)/heartkit study --out runs/study --resume

# The notebook tests keep what they executed in build/executed; make course-ci renders the site from it.
test: $(STAMP)
	rm -rf build/executed
	HEARTKIT_FAST=1 HEARTKIT_EXECUTED_DIR=$(CURDIR)/build/executed $(BIN)/python -m pytest -q -ra --timeout=900 -n 2 --dist worksteal

# The numerics-sensitive tests (marker `numerics`, tests/conftest.py) once more under other CPU kernels:
# PyTorch's scalar kernels, OpenBLAS's Sandybridge kernels (AVX, no FMA), MKL without AVX2, one thread per
# worker. A test that assumed bit-equality of floats fails here, not on a user's machine. CI runs it too.
KERNELS := ATEN_CPU_CAPABILITY=default OPENBLAS_CORETYPE=Sandybridge MKL_ENABLE_INSTRUCTIONS=SSE4_2 \
	OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
test-kernels: $(STAMP)
	$(KERNELS) HEARTKIT_FAST=1 $(BIN)/python -m pytest -q -ra --timeout=900 -n 2 -m numerics

# The course as a static site in build/course/ (open build/course/index.html): every notebook and its solutions
# executed, the docs and the study report. With the notebooks' own defaults (up to ~45 min on 2 cores); SMALL=1
# (or make course-ci) uses the notebook tests' small sizes, as CI does.
course: $(STAMP)
	$(BIN)/python scripts/build_course.py $(if $(filter-out 0,$(SMALL)),--small)

# CI, after make test: the site from the notebooks make test executed (build/executed; any it did not run are
# run here with the small sizes), then the browser check of every page (tests/test_course_site.py).
course-ci: $(STAMP)
	$(BIN)/python scripts/build_course.py --small --reuse build/executed --out build/course
	HEARTKIT_COURSE_SITE=$(CURDIR)/build/course $(BIN)/python -m pytest -q -ra --timeout=900 -n 0 tests/test_course_site.py

lab: $(STAMP)
	$(BIN)/jupyter lab notebooks/

bench: $(STAMP)
	for b in benchmarks/*.py; do echo "== $$b"; $(BIN)/python $$b || exit 1; done

clean:
	rm -rf runs .pytest_cache
