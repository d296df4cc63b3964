"""Build the sketch for the Arduino Mega 2560 with avr-g++ and the Arduino AVR core.

    python firmware/build.py [--out DIR] [--core DIR] [--json]

Compiles the Arduino core and the Wire library as the Arduino IDE would (warnings off: they are
not ours) and the sketch with its `src/` (`-Wall -Wextra -Werror`), links `ara_firmware.elf`
and writes `ara_firmware.hex` into DIR (default `firmware/build`), then checks the image fits
the board: flash under the bootloader's limit, and static RAM leaving room for the stack.
The core is found in `--core` or the Debian package `arduino-core-avr`
(/usr/share/arduino/hardware/arduino/avr); the compiler is Debian's `gcc-avr` (`make setup`
installs both). Exit 0 when the image builds and fits, 2 otherwise, with one line on stderr.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

HERE = Path(__file__).resolve().parent
SKETCH = HERE / "ara_firmware"
DEFAULT_CORE = Path("/usr/share/arduino/hardware/arduino/avr")
MCU, F_CPU, BOARD = "atmega2560", "16000000L", "AVR_MEGA2560"
FLASH_LIMIT = 253952  # boards.txt: the Mega 2560's upload.maximum_size (bootloader excluded)
RAM_LIMIT = 8192  # upload.maximum_data_size
STACK_RESERVE = 1536  # [bytes] kept free for the stack and the ISRs' frames

COMMON = [
    f"-mmcu={MCU}",
    f"-DF_CPU={F_CPU}",
    "-DARDUINO=10807",
    f"-DARDUINO_{BOARD}",
    "-DARDUINO_ARCH_AVR",
    "-Os",
    "-ffunction-sections",
    "-fdata-sections",
]
CXX = ["-std=gnu++11", "-fno-exceptions", "-fno-threadsafe-statics", "-fpermissive"]
OURS = ["-Wall", "-Wextra", "-Werror"]
# Debian's gcc-avr (5.4) defines DECIMAL_DIG for C99 only; the core (written for the IDE's gcc 7)
# uses it from C++
THEIRS = ["-w", "-DDECIMAL_DIG=__DECIMAL_DIG__"]


class BuildError(Exception):
    """The image did not build or does not fit; the message is one line."""


def _tool(name: str) -> str:
    path = shutil.which(name)
    if path is None:
        raise BuildError(f"{name} not found: install gcc-avr and avr-libc (make setup does)")
    return path


def _run(cmd: list[str], what: str) -> None:
    done = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        first = next((ln for ln in done.stderr.splitlines() if "error" in ln), done.stderr.strip())
        raise BuildError(f"{what} failed: {first[:300]}")


def _sources(core: Path) -> tuple[list[Path], list[Path]]:
    """(theirs, ours): the core and Wire, then the sketch's own sources."""
    theirs = sorted(
        p for p in (core / "cores/arduino").iterdir() if p.suffix in (".c", ".cpp", ".S")
    )
    wire = core / "libraries/Wire/src"
    theirs += [wire / "Wire.cpp", wire / "utility/twi.c"]
    ours = [SKETCH / "ara_firmware.ino"] + sorted((SKETCH / "src").rglob("*.cpp"))
    return theirs, ours


def build(out: Path, core: Path = DEFAULT_CORE) -> dict:
    gcc, gxx = _tool("avr-gcc"), _tool("avr-g++")
    objcopy, size = _tool("avr-objcopy"), _tool("avr-size")
    if not (core / "cores/arduino/Arduino.h").is_file():
        raise BuildError(f"no Arduino AVR core at {core}: install arduino-core-avr (make setup)")
    includes = [
        f"-I{core / 'cores/arduino'}",
        f"-I{core / 'variants/mega'}",
        f"-I{core / 'libraries/Wire/src'}",
        f"-I{core / 'libraries/Wire/src/utility'}",
    ]
    theirs, ours = _sources(core)
    out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        objs: list[tuple[list[str], str]] = []
        for k, src in enumerate(theirs + ours):
            obj = str(Path(tmp) / f"{k:03d}_{src.stem}.o")
            mine = src in ours
            if src.suffix == ".c":
                cmd = [gcc, *COMMON, "-std=gnu11", "-w", *includes]
            elif src.suffix == ".S":
                cmd = [gcc, *COMMON, "-x", "assembler-with-cpp", *includes]
            else:
                cmd = [gxx, *COMMON, *CXX, *(OURS if mine else THEIRS), *includes]
                if src.suffix == ".ino":  # what the IDE does to a sketch
                    cmd += ["-x", "c++", "-include", "Arduino.h"]
            objs.append(([*cmd, "-c", str(src), "-o", obj], obj))
        with ThreadPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
            list(pool.map(lambda job: _run(job[0], f"compiling {Path(job[0][-3]).name}"), objs))
        elf = out / "ara_firmware.elf"
        _run(
            [
                gcc,
                f"-mmcu={MCU}",
                "-Os",
                "-Wl,--gc-sections",
                "-o",
                str(elf),
                *(o for _, o in objs),
                "-lm",
            ],
            "linking",
        )
    hex_path = out / "ara_firmware.hex"
    hex_path.unlink(missing_ok=True)  # an image that does not fit leaves nothing to flash
    sections = _sections(size, elf)
    flash = sections.get(".text", 0) + sections.get(".data", 0)
    ram = sections.get(".data", 0) + sections.get(".bss", 0)
    result = {
        "mcu": MCU,
        "elf": str(elf),
        "hex": str(hex_path),
        "flash_bytes": flash,
        "flash_limit_bytes": FLASH_LIMIT,
        "ram_bytes": ram,
        "ram_limit_bytes": RAM_LIMIT,
        "stack_reserve_bytes": STACK_RESERVE,
    }
    if flash > FLASH_LIMIT:
        raise BuildError(f"image is {flash} bytes: over the Mega's {FLASH_LIMIT} of flash")
    if ram + STACK_RESERVE > RAM_LIMIT:
        raise BuildError(
            f"static RAM {ram} bytes leaves under {STACK_RESERVE} of {RAM_LIMIT} for the stack"
        )
    _run([objcopy, "-O", "ihex", "-R", ".eeprom", str(elf), str(hex_path)], "objcopy")
    return result


def _sections(size: str, elf: Path) -> dict[str, int]:
    done = subprocess.run([size, "-A", str(elf)], capture_output=True, text=True, check=True)
    sections = {}
    for line in done.stdout.splitlines():
        parts = line.split()
        if len(parts) >= 2 and parts[0].startswith(".") and parts[1].isdigit():
            sections[parts[0]] = int(parts[1])
    return sections


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=HERE / "build", help="output directory")
    parser.add_argument("--core", type=Path, default=DEFAULT_CORE, help="Arduino AVR core")
    parser.add_argument("--json", action="store_true", help="print the sizes as one JSON object")
    args = parser.parse_args(argv)
    try:
        result = build(args.out, args.core)
    except (BuildError, OSError) as exc:
        sys.stderr.write(f"firmware build: {exc}\n")
        return 2
    if args.json:
        sys.stdout.write(json.dumps(result) + "\n")
    else:
        sys.stdout.write(
            f"{result['hex']}: flash {result['flash_bytes']} / {FLASH_LIMIT} bytes, "
            f"static RAM {result['ram_bytes']} / {RAM_LIMIT} bytes\n"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
