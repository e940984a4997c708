; shadowing
(var x 'outer) (defun f (x) x) (print (f 'inner)) (print x)
