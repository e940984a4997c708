; c[ad]r compositions
(var l '(a b c d e))
(print (cddr l))
(print (caddr l))
(print (cdddr l))
(print (cadddr l))
(print (caddr '(x)))
