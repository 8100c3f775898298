# trailarm -- two-command quick start: `make demo`, `make test`.
# Every target creates/refreshes the local virtual environment itself, so a fresh clone needs nothing else.

PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-stamp

.PHONY: setup fmus ssp test demo report bench lint clean fmus-win64 test-win64 soak

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e ".[test,plots]"
	touch $(STAMP)

setup: $(STAMP)

# FMUs into build/fmus/, SSP packages into build/ssp/ (all validated)
fmus: $(STAMP)
	$(BIN)/trailarm build

ssp: fmus

# the native FMUs (controller, quarter car, vehicle) with their win64 DLLs: needs MinGW-w64 (Debian: apt-get install gcc-mingw-w64-x86-64)
fmus-win64: $(STAMP)
	@command -v x86_64-w64-mingw32-gcc >/dev/null || { echo "make fmus-win64: x86_64-w64-mingw32-gcc not found; install MinGW-w64 (Debian: sudo apt-get install gcc-mingw-w64-x86-64)"; exit 1; }
	TRAILARM_REQUIRE_WIN64=1 $(BIN)/trailarm build

# the win64 DLLs under Wine through the MinGW-built C test hosts (skips with a message without Wine/MinGW)
test-win64: fmus-win64
	$(BIN)/python -m pytest -q -m wine tests/test_native_fmu.py tests/test_native_plant_wine.py tests/test_pyfmu_status.py

test: fmus
	$(BIN)/python -m pytest -q

demo: fmus
	$(BIN)/trailarm demo

report: fmus
	$(BIN)/trailarm report

# fuzzing (>= 2,000 inputs per test) and long/repeated runs (1 h drive, 200 instantiate/free cycles); not in `make test`
soak: fmus
	nice -n 10 $(BIN)/python -m pytest -q -m "fuzz or soak" tests

bench: fmus
	$(BIN)/python bench/run.py $(BENCH_ARGS)

lint: $(STAMP)
	$(BIN)/ruff check plant controller fmus cosim study src tests bench tools
	$(BIN)/mypy src plant controller fmus/trailarm cosim study bench tools

clean:
	rm -rf build out
