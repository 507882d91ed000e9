"""Real SIGINT/SIGTERM inside one long call into the engine (offnet.InterruptScope under every
binding call), in a child Python process: a first Ctrl-C comes back as KeyboardInterrupt once the
call ends; a second one, or the first after OFFNET_STOP_GRACE_S, ends the process with 130 (143
for SIGTERM) while the call still runs, as the CLI does."""

import os
import signal
import subprocess
import sys
import time

# The CPU reference of OFF-Net b1 at SIZE: seconds of C++ work in one call that polls no flag.
CHILD = """
import sys
import numpy as np
import offnet
w, h = (int(v) for v in sys.argv[1].split("x"))
m = offnet.random_model("offnet-b1", 0)
x = np.zeros((1, 3, h, w), np.float32)
print("calling", flush=True)
try:
    m.forward(x, x)
    print("returned", flush=True)
except KeyboardInterrupt:
    print("KeyboardInterrupt", flush=True)
print("after", flush=True)
"""


def start(size, grace=None):
    env = dict(os.environ)
    env.pop("OFFNET_STOP_GRACE_S", None)
    if grace:
        env["OFFNET_STOP_GRACE_S"] = str(grace)
    child = subprocess.Popen([sys.executable, "-c", CHILD, size], stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True, env=env)
    assert child.stdout.readline().strip() == "calling"
    time.sleep(0.5)  # inside forward()
    return child


def finish(child, timeout):
    try:
        out, err = child.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        child.kill()
        raise AssertionError("the child did not end in %d s after the signal" % timeout)
    return child.returncode, out, err


def test_a_first_ctrl_c_is_a_keyboard_interrupt_after_the_call():
    # b1 at 256x128 on the CPU reference: about 5 s on a 2-core Zen 5, well inside the grace.
    child = start("256x128", grace=120)
    child.send_signal(signal.SIGINT)
    rc, out, err = finish(child, 120)
    assert rc == 0, err
    assert out.split() == ["KeyboardInterrupt", "after"], out + err


def test_a_second_ctrl_c_ends_the_process_inside_the_call():
    child = start("1280x704")  # a minute of work: the call is still running
    started = time.monotonic()
    child.send_signal(signal.SIGINT)
    time.sleep(0.3)
    child.send_signal(signal.SIGINT)
    rc, out, err = finish(child, 20)
    assert rc == 130, err
    assert "a second signal" in err
    assert "returned" not in out and "after" not in out
    assert time.monotonic() - started < 15


def test_the_grace_period_ends_a_call_after_sigterm():
    child = start("1280x704", grace=1)
    started = time.monotonic()
    child.send_signal(signal.SIGTERM)
    rc, out, err = finish(child, 20)
    assert rc == 143, err
    assert "grace period" in err
    assert "after" not in out
    assert 0.9 < time.monotonic() - started < 15
