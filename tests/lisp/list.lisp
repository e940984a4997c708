; list
(print '(a b c))
