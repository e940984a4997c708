; longer
(print (longer? '(a b c) '(d e))) (print (longer? '(a) '(d e)))
