# The initial environment of a demonstration; sent before its first action. It starts a new
# demonstration (and a new inference machine) on the bridge; the bridge answers on demo/ack.
std_msgs/Header header
string demo          # the demonstration's name; its actions and its end carry the same name
string stream_id     # chosen by the client, the same when it resends this message: a repeat
                     # of the current demonstration's (demo, stream_id) is acknowledged as a
                     # duplicate and changes nothing; empty: always a new demonstration
Object[] objects
