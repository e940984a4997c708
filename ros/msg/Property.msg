# One property of an object: name and value. A value is written as in a .demo file: a
# symbol (c4, true, none) or a number (2.0); numbers are read with the demo reader's rules.
string name
string value
