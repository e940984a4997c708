; Read two expressions and print them the other way round; (read) gives NIL after the last.
(var a (read))
(var b (read))
(print b a)
(print (read))
