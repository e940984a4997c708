; dolist's result form is its value, with the variable still bound to the last element
(print (dolist (x '(a b c) (list 'last x)) (print x)))
(print (dolist (x '(a b))))
(print (dolist (x NIL 'empty)))
