; print takes several arguments, one line; its value is the last
(print 'a '(b c) 'd)
(print (print 'x 'y))
(print car cons)
