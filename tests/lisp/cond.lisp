; cond
(print (cond ((eq 'a 'b) 'first) ((eq 'a 'a) 'second) (true 'third)))
