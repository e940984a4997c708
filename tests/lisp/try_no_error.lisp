; try no error
(print (try 'fine 'caught))
