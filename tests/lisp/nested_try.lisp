; nested try
(print (try (try (raise) (raise)) 'outer))
