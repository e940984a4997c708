; var setq
(var x 'q) (print x) (setq x 'r) (print x)
