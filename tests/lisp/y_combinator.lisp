; y combinator
(var Y (lambda (f) ((lambda (x) (f (lambda (v) ((x x) v)))) (lambda (x) (f (lambda (v) ((x x) v))))))) (var len (Y (lambda (self) (lambda (l) (if l (cons 'i (self (cdr l))) NIL))))) (print (len '(a b c)))
