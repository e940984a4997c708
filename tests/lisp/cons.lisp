; cons
(print (cons 'x '(y)))
