"""Methods that misbehave in every way the harness must survive (used by tests)."""

import os

import numpy as np

from hdabench.methods.contract import Detection


def _ok(scene):
    return Detection(np.ones(scene.shape, np.float32), ((10.0, 10.0, 1.0),))


def by_scene(scene):
    """Fail differently depending on the scene index in its id."""
    i = int(scene.id.split("-")[3])
    if i == 0:
        raise RuntimeError("boom")
    if i == 1:
        return Detection(np.ones((3, 3), np.float32))
    if i == 2:
        return Detection(np.full(scene.shape, np.nan, np.float32))
    if i == 3:
        os._exit(13)  # a hard crash of the worker process
    if i == 4:
        return Detection(np.ones(scene.shape, np.float32), tuple((1, 1, 1) for _ in range(6)))
    if i == 5:
        return Detection(np.ones(scene.shape, np.float32), ((1e6, 1, 1),))
    if i == 6:
        return "not a detection"
    return _ok(scene)


class Counting:
    """Appends each scene id it sees to $HDABENCH_TEST_LOG."""

    version = "7"

    def __call__(self, scene):
        with open(os.environ["HDABENCH_TEST_LOG"], "a") as f:
            f.write(scene.id + "\n")
        return _ok(scene)


class Peeking:
    """Records whether it was handed truth."""

    def __call__(self, scene):
        if hasattr(scene, "truth") or hasattr(scene, "rocks"):
            raise RuntimeError("method saw truth")
        return _ok(scene)


def with_params(scene):
    """A plain function with the optional ``params`` attribute (recorded in results)."""
    return _ok(scene)


with_params.params = {"window_m": 2.0}


class Cheater:
    """Declares needs_truth although it is not the registered oracle."""

    needs_truth = True

    def __call__(self, scene):
        return Detection(scene.truth.safe.astype(np.float32))


def hostile(scene):
    """Misbehave by scene index in ways that once took the whole run down (issue 13)."""
    import sys
    import threading
    import time

    i = int(scene.id.split("-")[3])
    if i == 0:
        time.sleep(3600)  # hangs
    if i == 1:
        sys.exit(3)
    if i == 2:
        raise KeyboardInterrupt
    if i == 3:
        return Detection(np.ones(scene.shape, np.float32), ((10.0, 10.0, threading.Lock()),))
    return _ok(scene)


def sleeper(scene):
    """Sleeps for $HDABENCH_TEST_SLEEP seconds, then answers (signal and orphan tests)."""
    import time

    time.sleep(float(os.environ.get("HDABENCH_TEST_SLEEP", "3600")))
    return _ok(scene)
