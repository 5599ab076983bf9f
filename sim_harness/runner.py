"""Run a `SimVehicle` in a background thread with its own event loop (for sync tests and demos)."""

from __future__ import annotations

import asyncio
import threading

from sim_harness.config import VehicleConfig
from sim_harness.vehicle import Address, SimVehicle


class VehicleThread:
    """A running vehicle in its own thread: `.vehicle`, `.address`, `.stop()`; also a context manager."""

    def __init__(self, config: VehicleConfig) -> None:
        self.config = config
        self.vehicle: SimVehicle | None = None
        self._ready = threading.Event()
        self._error: BaseException | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._stop: asyncio.Event | None = None
        self._thread = threading.Thread(target=self._main, name="sim-harness", daemon=True)

    def start(self, timeout_s: float = 10.0) -> VehicleThread:
        self._thread.start()
        if not self._ready.wait(timeout_s):
            raise TimeoutError("the simulated vehicle did not start")
        error, self._error = self._error, None
        if error is not None:
            self._thread.join(1.0)
            raise error
        return self

    @property
    def address(self) -> Address:
        assert self.vehicle is not None
        return self.vehicle.address

    @property
    def running(self) -> bool:
        return self._thread.is_alive()

    def call(self, function, *args):
        """Run function(*args) on the vehicle's loop and return its result (for the test setters)."""
        assert self._loop is not None
        future = asyncio.run_coroutine_threadsafe(_call(function, *args), self._loop)
        return future.result(timeout=10.0)

    def stop(self, timeout_s: float = 10.0) -> None:
        """Stop the vehicle and join its thread; raises what the vehicle failed with, if it did."""
        if self._loop is not None and self._stop is not None and self._thread.is_alive():
            self._loop.call_soon_threadsafe(self._stop.set)
        self._thread.join(timeout_s)
        error, self._error = self._error, None
        if error is not None:
            raise error

    def __enter__(self) -> VehicleThread:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.stop()

    def _main(self) -> None:
        asyncio.run(self._serve())

    async def _serve(self) -> None:
        self._loop = asyncio.get_running_loop()
        self._stop = asyncio.Event()
        try:
            async with SimVehicle(self.config) as vehicle:
                self.vehicle = vehicle
                self._ready.set()
                await self._stop.wait()
        except BaseException as exc:  # handed to the thread that called start()
            self._error = exc
            self._ready.set()


async def _call(function, *args):
    return function(*args)


def run_in_thread(config: VehicleConfig | None = None) -> VehicleThread:
    """Start a vehicle in a background thread; returns once it is bound. Stop it with `.stop()`."""
    return VehicleThread(config or VehicleConfig()).start()
