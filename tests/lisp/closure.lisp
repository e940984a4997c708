; closure
(var mk (lambda (x) (lambda (y) (list x y)))) (var g (mk 'one)) (print (g 'two))
