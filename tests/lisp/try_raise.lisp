; try raise
(print (try (raise) 'caught))
