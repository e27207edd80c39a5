"""A worker function for the crash-tolerance test: the real trial runner, except that it segfaults its own process
on the trials of one category (injected through ``pool.WorkerFns``; production code has no crash switch)."""

import os
import signal

from grasptune_sdk.bench import runner

CRASH_CATEGORY = "lemon"


def run_or_segfault(trial, controllers, recorded=None):
    if trial.category == CRASH_CATEGORY and trial.index == 0:
        os.kill(os.getpid(), signal.SIGSEGV)
    return runner.run_trial(trial, controllers, recorded)
