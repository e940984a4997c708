; class methods call methods
(defclass Counter NIL
  (init () (set_attr self 'n NIL))
  (tick () (set_attr self 'n (cons 'i n)))
  (twice () (send self 'tick) (send self 'tick) n))
(var c (new Counter))
(print (send c 'twice))
