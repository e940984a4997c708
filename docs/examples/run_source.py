"""Run a LISP program on the machine from Python, on the check backend (the network
beside the emulator), and print what it printed, its timesteps and what it learned.

Run from anywhere: ``python3 docs/examples/run_source.py``.
"""

from neuroceril.vm.machine import run_source

res = run_source("(defun f (x) (cons x x)) (print (f 'a))", backend="check")
print(repr(res.output), res.reason, res.timesteps)
print({k: v for k, v in res.metrics.items() if k != "setup_timesteps"})
