; (repl): the rest of the input is a read-eval-print session; each value is printed
(print 'program)
(repl)
