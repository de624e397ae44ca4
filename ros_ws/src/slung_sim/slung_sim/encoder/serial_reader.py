"""Lines from a serial port on a thread, with their arrival times, reconnecting.

:class:`SerialLineReader` opens the port (pyserial), reads lines and hands each, with
its host arrival time (``time.time()``, the ROS system clock), to a callback. A port
that fails (a device unplugged: the read raises, or returns end-of-file) is closed and
reopened every ``reconnect_period_s`` until it is back; each change is reported
through ``on_event``. :func:`open_port` is the first open, whose failure is the node's
one clear start-up error. Each open discards what the driver buffered before it (lines
whose arrival time says nothing of when they were sampled). No rclpy: the node gives the callbacks.
"""
from __future__ import annotations

import contextlib
import threading
import time
from collections.abc import Callable

import serial

from slung_sim.errors import SlungSimError

#: How long one read waits before the thread checks whether it must stop [s].
READ_TIMEOUT_S: float = 0.1


def open_port(port: str, baud_rate: int) -> serial.Serial:
    """Open ``port``; SlungSimError naming it and the reason if it cannot be."""
    try:
        device = serial.Serial(port, baud_rate, timeout=READ_TIMEOUT_S)
        # Lines the driver held from before the port was opened arrive all at once: their
        # arrival times say nothing of when they were sampled.
        device.reset_input_buffer()
        return device
    except (serial.SerialException, OSError, ValueError) as exc:
        reason = getattr(exc, 'strerror', None) or str(exc)
        raise SlungSimError(f'port={port!r}: cannot open the encoder\'s serial port at '
                            f'{baud_rate} baud ({reason})') from None


class SerialLineReader:
    """A thread reading lines from a serial port; see the module docstring.

    Parameters
    ----------
    port : str
        Device path (``/dev/ttyUSB0``, a pty symlink).
    baud_rate : int
    on_line : callable
        ``on_line(text, host_time_s)`` for every line (called on the thread).
    on_event : callable
        ``on_event(kind, text)`` with kind ``disconnected`` or ``connected``.
    reconnect_period_s : float
        Wait between attempts to reopen a lost port [s].
    first : serial.Serial, optional
        A port already opened (by :func:`open_port`).
    """

    def __init__(self, port: str, baud_rate: int, on_line: Callable[[str, float], None],
                 on_event: Callable[[str, str], None], reconnect_period_s: float = 0.5,
                 first: serial.Serial | None = None) -> None:
        self.port = port
        self.baud_rate = baud_rate
        self._on_line = on_line
        self._on_event = on_event
        self._period = reconnect_period_s
        self._serial = first
        self._stop = threading.Event()
        self.connected = first is not None
        self.reconnects = 0
        self.disconnects = 0
        self._thread = threading.Thread(target=self._run, name='encoder-serial', daemon=True)

    def start(self) -> None:
        self._thread.start()

    def stop(self, timeout_s: float = 2.0) -> None:
        """End the thread (within one read timeout) and close the port."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=timeout_s)
        if self._serial is not None:
            with contextlib.suppress(serial.SerialException, OSError):
                self._serial.close()
            self._serial = None

    @property
    def alive(self) -> bool:
        return self._thread.is_alive()

    def _run(self) -> None:
        pending = b''
        while not self._stop.is_set():
            if self._serial is None:
                try:
                    self._serial = open_port(self.port, self.baud_rate)
                except SlungSimError:
                    self._stop.wait(self._period)
                    continue
                self.connected = True
                self.reconnects += 1
                pending = b''
                self._on_event('connected', f'{self.port} reopened')
            try:
                chunk = self._serial.read(max(1, self._serial.in_waiting))
            except (serial.SerialException, OSError, TypeError) as exc:
                self._lost(f'{self.port}: {exc}')
                continue
            arrival = time.time()
            if not chunk:
                continue
            pending += chunk
            *lines, pending = pending.split(b'\n')
            for raw in lines:
                self._on_line(raw.decode('ascii', errors='replace'), arrival)
            if len(pending) > 4096:   # no newline for that long: a stuck stream
                self._on_line(pending[:80].decode('ascii', errors='replace'), arrival)
                pending = b''

    def _lost(self, text: str) -> None:
        self.disconnects += 1
        self.connected = False
        try:
            if self._serial is not None:
                self._serial.close()
        except (serial.SerialException, OSError):
            pass
        self._serial = None
        self._on_event('disconnected', text)
        self._stop.wait(self._period)
