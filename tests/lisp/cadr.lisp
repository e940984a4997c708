; cadr and comments
(print (cadr '(a b c))) ; the second element
(print (cadr '(x)))
