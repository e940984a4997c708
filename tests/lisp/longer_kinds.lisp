; longer? is false unless its first argument is a list longer than the second
(print (longer? '(a b) '(c)) (longer? '(a) '(c)) (longer? '(a) NIL))
(print (longer? 'a NIL) (longer? NIL NIL) (longer? '(a b) 'x))
