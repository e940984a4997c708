; label: a function that can call itself by a name bound only for it
((label walk (lambda (x) (if x (progn (print (car x)) (walk (cdr x)))))) '(a b c))
(print (try walk 'unbound-outside))
(var count (label f (lambda (x) (if x (cons 'i (f (cdr x))) NIL))))
(print (count '(p q)))
