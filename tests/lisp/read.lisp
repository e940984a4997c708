; read: (read) returns the next expression of the input
(print (read))
