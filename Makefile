# Two commands for users: `make demo` and `make test`.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

# Debian packages the firmware tests need: host g++ plus the AVR toolchain and simavr.
FIRMWARE_DEBS := g++ make gcc-avr avr-libc simavr libsimavr-dev libelf-dev pkg-config
# The browser the lab dashboard's tests drive through Playwright (its own download cannot work offline).
BROWSER_DEBS := chromium

.PHONY: demo test install firmware-tools browser-tools bench clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip

# torch is pinned and installed in the same command as the rest, so pip never
# resolves an unpinned torch (which would be a multi-GB CUDA download).
$(STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/pip install --quiet "torch==2.13.0" -e ".[all,docs,test,peers,ray]"
	touch $(STAMP)

install: $(STAMP)

# reproduce's last step is the quick multi-robot bench (`coilbot bench --quick`): results/bench.md|json;
# then a screenshot of the lab dashboard during a run: results/lab_dashboard.png.
demo: $(STAMP) browser-tools
	$(BIN)/coilbot reproduce --out results
	$(BIN)/coilbot lab --screenshot results/lab_dashboard.png

# Installs the firmware toolchain with apt when it is missing (root, Debian).
firmware-tools:
	@if command -v avr-g++ >/dev/null && command -v simavr >/dev/null && pkg-config --exists simavr 2>/dev/null; then :; \
	elif command -v apt-get >/dev/null && [ "$$(id -u)" = 0 ]; then \
		echo "installing the firmware toolchain: $(FIRMWARE_DEBS)"; \
		apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $(FIRMWARE_DEBS) >/dev/null; \
	else \
		echo "firmware tests need: $(FIRMWARE_DEBS) (apt-get install as root), or set COILBOT_SKIP_AVR=1"; \
	fi

# Installs Debian's chromium with apt when it is missing (root, Debian).
browser-tools:
	@if [ -x /usr/bin/chromium ]; then :; \
	elif command -v apt-get >/dev/null && [ "$$(id -u)" = 0 ]; then \
		echo "installing the browser for the lab tests: $(BROWSER_DEBS)"; \
		apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $(BROWSER_DEBS) >/dev/null; \
	else \
		echo "lab browser tests need: $(BROWSER_DEBS) (apt-get install as root), or set COILBOT_SKIP_BROWSER=1"; \
	fi

# ruff (configured in pyproject.toml) first: a lint finding fails the run before the suite starts.
test: $(STAMP) firmware-tools browser-tools
	$(BIN)/ruff check .
	$(BIN)/python -m pytest -q

bench: $(STAMP)
	for b in benchmarks/*.py; do $(BIN)/python $$b || exit 1; done

# The docs site (mkdocs-material, API reference from the docstrings; the `docs`
# extra, installed with the rest) into site/.
.PHONY: docs
docs: $(STAMP)
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict --site-dir site

clean:
	rm -rf $(VENV) results site
