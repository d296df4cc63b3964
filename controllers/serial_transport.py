"""The byte transport under the Arduino link: a pyserial port opened by URL, nothing more.

`serial.serial_for_url` opens a real device (`/dev/ttyACM0`), a pseudo-terminal path or a
`loop://` URL with the same code. Opening is exclusive (a port another process holds is
reported busy), the baud rate must be one the protocol allows, and every OS-level failure
becomes a `BackendError` with one readable line. Framing is not done here.
"""

from __future__ import annotations

import errno
import io
import os
import select

import serial

from controllers.hardware import BackendError

SUPPORTED_BAUD = (115_200, 250_000, 500_000, 1_000_000)  # docs/protocol.md, "Physical layer"


class PortClosed(BackendError):
    """The port went away while in use (cable pulled, device reset)."""


class SerialTransport:
    """Open `url` at `baud`; `write(bytes)`, `read(timeout_s) -> bytes`, `close()`."""

    def __init__(self, url: str, baud: int):
        if baud not in SUPPORTED_BAUD:
            allowed = ", ".join(map(str, SUPPORTED_BAUD))
            raise BackendError(f"baud rate {baud} is not one the link supports ({allowed})")
        self.url = url
        self.baud = baud
        self.port: serial.SerialBase | None = None

    @property
    def is_open(self) -> bool:
        return self.port is not None and self.port.is_open

    def open(self) -> None:
        local = "://" not in self.url
        if local and not os.path.exists(self.url):
            raise BackendError(f"serial port {self.url} does not exist")
        try:
            kwargs = {"exclusive": True} if local else {}
            self.port = serial.serial_for_url(self.url, baudrate=self.baud, timeout=0, **kwargs)
        except serial.SerialException as exc:
            text = str(exc)
            if "exclusively lock" in text or "Resource temporarily unavailable" in text:
                busy = f"serial port {self.url} is busy (held by another process)"
                raise BackendError(busy) from exc
            raise BackendError(f"cannot open serial port {self.url}: {_first_line(text)}") from exc
        except (OSError, ValueError) as exc:
            raise BackendError(f"cannot open serial port {self.url}: {exc}") from exc

    def close(self) -> None:
        if self.port is not None:
            try:
                self.port.close()
            finally:
                self.port = None

    def write(self, data: bytes) -> None:
        if not self.is_open:
            raise PortClosed(f"serial port {self.url} is closed")
        try:
            self.port.write(data)
        except (serial.SerialException, OSError) as exc:
            raise PortClosed(f"serial port {self.url} failed on write: {exc}") from exc

    def read(self, timeout_s: float = 0.0) -> bytes:
        """Whatever bytes arrive within `timeout_s` [s] (returns as soon as any are there)."""
        if not self.is_open:
            raise PortClosed(f"serial port {self.url} is closed")
        port = self.port
        try:
            fd = port.fileno()
        except (AttributeError, io.UnsupportedOperation, serial.SerialException):
            fd = None  # a URL port (loop://) without a file descriptor
        try:
            if fd is not None:
                ready, _, _ = select.select([fd], [], [], max(timeout_s, 0.0))
                if not ready:
                    return b""
                data = os.read(fd, 4096)
                if not data:
                    raise PortClosed(f"serial port {self.url} hung up")
                return data
            port.timeout = max(timeout_s, 0.0)
            first = port.read(1)
            return first + port.read(port.in_waiting) if first else b""
        except OSError as exc:
            if exc.errno in (errno.EAGAIN, errno.EINTR):
                return b""
            raise PortClosed(f"serial port {self.url} failed on read: {exc}") from exc
        except serial.SerialException as exc:
            raise PortClosed(f"serial port {self.url} failed on read: {exc}") from exc


def _first_line(text: str) -> str:
    return text.strip().splitlines()[0] if text.strip() else "unknown error"
