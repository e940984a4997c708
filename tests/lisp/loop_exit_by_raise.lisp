; loop exit by raise
(var n '(1 2 3)) (print (try (loop (print (car n)) (setq n (cdr n)) (if n NIL (raise))) 'done))
