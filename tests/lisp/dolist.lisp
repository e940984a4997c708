; dolist
(dolist (x '(a b c)) (print x))
