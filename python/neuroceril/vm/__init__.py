"""The neural LISP virtual machine.

Stages, one module each: `image` lays s-expressions out as memory cells; `micro` is the
microcode assembler; `language` names what the interpreter knows (special forms,
primitives, types, errors); `layout` is the machine's regions and connections; `coder`
and the modules of `routines` write the LISP interpreter in microcode, which
`interpreter` assembles; `build` compiles all of it into an engine network; `machine`
runs a program on the neural, emulated or check backend and reports its metrics.
"""
