; let
(let ((a 'p) (b 'q)) (print (list a b)))
