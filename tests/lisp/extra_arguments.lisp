; a function given more arguments than it has parameters raises, and missing ones are NIL
(defun one (x) x)
(print (try (one 'a 'b) 'caught))
(defun two (x y) (list x y))
(print (two 'a))
(print (try ((lambda () 'z) 'extra) 'caught-too))
