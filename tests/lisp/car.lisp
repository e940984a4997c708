; car
(print (car '(a b)))
