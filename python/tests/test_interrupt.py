"""Ctrl-C during Freespace.run_many stops it between two frames (KeyboardInterrupt), and the
Freespace and the module work afterwards; the GIL is released while a frame runs."""

import os
import signal
import threading
import time

import numpy as np

import offnet


def test_keyboard_interrupt_stops_run_many(orfd_arrays):
    fs = offnet.Freespace()
    _, image, depth, calib = orfd_arrays[0]
    want = fs.run(image, depth, calib)
    frames = [(image, depth, calib)] * 200  # minutes, were it not stopped
    # A real SIGINT, as Ctrl-C sends: inside the engine it reaches offnet's handler (InterruptScope),
    # and run_many's sequence stops between two frames.
    timer = threading.Timer(0.5, lambda: os.kill(os.getpid(), signal.SIGINT))
    start = time.monotonic()
    timer.start()
    try:
        fs.run_many(frames)
        raise AssertionError("run_many finished: the interrupt was not seen")
    except KeyboardInterrupt:
        pass
    finally:
        timer.cancel()
    assert time.monotonic() - start < 20  # stopped after the frame in flight
    got = fs.run(image, depth, calib)
    assert all(np.array_equal(a, b) for a, b in zip(got, want))
    assert len(fs.run_many(frames[:2])) == 2
    assert offnet.devices()


def test_gil_released_during_a_frame(orfd_arrays):
    fs = offnet.Freespace()
    _, image, depth, calib = orfd_arrays[0]
    ticks, running = [0], [True]

    def count():
        while running[0]:
            ticks[0] += 1
            time.sleep(0.001)

    counter = threading.Thread(target=count)
    counter.start()
    fs.run(image, depth, calib)  # hundreds of milliseconds of C++ work
    running[0] = False
    counter.join()
    assert ticks[0] > 20, "the other thread did not run while the frame ran"
