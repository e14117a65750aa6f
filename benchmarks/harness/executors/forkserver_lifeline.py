"""Imported first by the local executor's forkserver (its first preload module): binds the
forkserver to the runner that started it (:func:`benchmarks.harness.lifeline.die_with_parent`).

The forkserver would otherwise outlive a SIGKILLed runner: it exits once every holder of its
"alive" pipe has gone, and the workers it forked hold that pipe while they wait for an external
program's answer, and they end with the forkserver, not with the runner. Bound, the forkserver
ends with the runner, the workers with the forkserver, and the programs' process groups with
the workers. Importing this module binds the importing process to its parent, so nothing but
the forkserver imports it.
"""

from benchmarks.harness.lifeline import die_with_parent

die_with_parent(watchdog=False)  # the forkserver forks: no thread where the kernel's signal serves
