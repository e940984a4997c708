; eval
(print (eval '(car '(z w))))
