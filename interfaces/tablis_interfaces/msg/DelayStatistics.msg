# Round-trip delay statistics of one segment over the last window.
std_msgs/Header header
string segment                     # "master" or "slave"
string clock                       # "wall" or "sim": the time the round trips are measured in
float64 window_s                   # length of the window these numbers cover (s)
uint32 sent                        # probes sent in the window
uint32 received                    # probes that came back in the window
uint32 lost                        # probes not back within the loss timeout
float64 loss_ratio                 # lost / (received + lost), 0 when nothing is due
float64 mean_s                     # mean round trip (s); 0 when received == 0
float64 p50_s                      # median round trip (s)
float64 p99_s                      # 99th percentile round trip (s)
float64 max_s                      # largest round trip (s)
float64 min_s                      # smallest round trip (s)
