"""The neural LISP virtual machine.

Stages, one module each: `image` lays s-expressions out as memory cells; `micro` is the
microcode assembler; `interpreter` is the LISP interpreter written in microcode (and the
machine layout); `build` compiles all of it into an engine network; `machine` runs a
program on the neural, emulated or check backend and reports its metrics.
"""
