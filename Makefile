# ara-sim: `make run` and `make test` each do all set-up on a fresh machine.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
export MUJOCO_GL ?= egl
export PYOPENGL_PLATFORM ?= $(MUJOCO_GL)

# Debian libraries that headless MuJoCo rendering needs (EGL through Mesa, OSMesa as fallback),
# and the AVR toolchain with the Arduino core that builds the firmware for the board.
DEB_PKGS := libegl1 libgl1 libgles2 libegl-mesa0 libgl1-mesa-dri libosmesa6 \
            gcc-avr avr-libc arduino-core-avr

.PHONY: setup run test bench lint firmware clean

setup: $(STAMP)

$(STAMP): pyproject.toml Makefile
	@missing=""; for p in $(DEB_PKGS); do dpkg -s $$p >/dev/null 2>&1 || missing="$$missing $$p"; done; \
	if [ -n "$$missing" ]; then \
	  echo "installing Debian packages:$$missing"; \
	  if [ "$$(id -u)" = 0 ]; then SUDO=""; else SUDO="sudo"; fi; \
	  $$SUDO apt-get update -qq && DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -qq $$missing; \
	fi
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e '.[test,dev]'
	touch $(STAMP)

run: $(STAMP)
	@mkdir -p out
	$(BIN)/ara-sim run drive-wall --seed 0 --record out/drive-wall.rrd

# pytest exits 5 when it collected no test: that must fail CI, never pass it.
test: $(STAMP)
	$(BIN)/python -m pytest -n 2 -q; rc=$$?; \
	if [ $$rc -eq 5 ]; then echo "pytest collected no tests: failing"; exit 1; fi; exit $$rc

bench: $(STAMP)
	$(BIN)/ara-sim bench all --json

# the sketch for the Arduino Mega 2560: firmware/build/ara_firmware.hex (flash with avrdude)
firmware: $(STAMP)
	$(BIN)/python firmware/build.py --out firmware/build

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

clean:
	rm -rf $(VENV) out .pytest_cache .ruff_cache firmware/build
