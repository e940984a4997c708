; progn
(print (progn 'a 'b))
