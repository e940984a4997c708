# A change record: after the action, object.property is value (value as in Property).
string object
string property
string value
