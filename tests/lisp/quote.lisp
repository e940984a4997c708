; quote
(print (quote hello))
