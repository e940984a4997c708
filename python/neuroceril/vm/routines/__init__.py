"""The interpreter's routines, grouped by what they implement.

Every public function of these modules takes the
:class:`~neuroceril.vm.micro.Microcode` being written and its
:class:`~neuroceril.vm.coder.Coder`, adds its routines and returns nothing;
:func:`neuroceril.vm.interpreter.microcode` calls them in a fixed order.

* `evaluator` -- the program's main loop, eval, variable lookup, body, and applying a
  function: closures, methods, inits and the binding of their arguments;
* `forms` -- the special forms quote, if, progn, lambda, defun, var, setq, let, and, or,
  cond, label and repl;
* `primitives` -- the primitives on lists, atoms and hash tables, print, halt, eval,
  the printer and the making of cons cells;
* `exceptions` -- try, raise, and unwinding to the innermost handler;
* `loops` -- loop and dolist;
* `classes` -- namespace search, defclass, new, send and super;
* `attributes` -- get_attr, has_attr, set_attr, type, type-of, instance_of and chain;
* `reader` -- reading expressions from the input, interning symbols, and the REPL;
* `arithmetic` -- +, -, < and <= on the builder's table of integers;
* `ordered` -- makeorderedhash and hashkeys, and sethash and remhash on ordered tables.

The last two are the extensions (docs/machine-extensions.md), added after the others.
"""
