; try without handler
(print (try (car (raise))))
