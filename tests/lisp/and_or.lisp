; and or
(print (and 'a 'b)) (print (and 'a NIL)) (print (or NIL 'c)) (print (or NIL false))
