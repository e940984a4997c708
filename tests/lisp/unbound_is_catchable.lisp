; unbound is catchable
(print (try undefined-var 'handled))
