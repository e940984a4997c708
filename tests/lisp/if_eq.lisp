; if eq
(print (if (eq 'a 'a) 'yes 'no)) (print (if (eq 'a 'b) 'yes 'no))
