; and or: true or false, as in NeuroLISP and NeuroCERIL; evaluation stops early
(print (and 'a 'b)) (print (and 'a NIL)) (print (or NIL 'c)) (print (or NIL false))
(print (and)) (print (or))
(print (or 'first (raise)))
(print (and NIL (raise)))
