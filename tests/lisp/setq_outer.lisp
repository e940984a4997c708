; setq outer
(var x 'a) (defun set-x (v) (setq x v)) (set-x 'b) (print x)
