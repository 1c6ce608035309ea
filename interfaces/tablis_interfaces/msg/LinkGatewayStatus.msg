# A link_gateway's counters since start (/link/status, this host only).
std_msgs/Header header             # stamp: wall time of the report
string host                        # this host (master | slave)
string peer                        # the host across the link
string key_fingerprint             # names the link key in use (never the key itself)
bool peer_verified                 # a frame of the peer has passed the checks
uint64 sent                        # frames sent to the link (messages + hellos)
uint64 accepted                    # frames from the peer that passed every check
uint64 rejected_unsigned           # not a frame at all (e.g. a message published raw)
uint64 rejected_forged             # bad tag: another key, or altered on the way
uint64 rejected_unknown_link       # signed with our key by a link id that is not the peer's
uint64 rejected_replayed           # a timestamp accepted before, or our own frame sent back
uint64 rejected_too_old            # behind the replay window or older than max_age_s
uint64 unknown_channels            # verified, but for a topic this host does not receive
