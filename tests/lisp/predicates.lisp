; predicates
(print (atom 'a)) (print (atom '(a))) (print (listp NIL)) (print (not NIL))
