# One signed frame on the master-slave link (link_gateway; format and checks:
# tablis_teleop/core/network/signing.py): header (magic, version, link id,
# channel = topic, 48-bit timestamp in 10 us ticks, length), the forwarded
# message's serialized bytes, and a 16-byte HMAC-SHA256 tag.
uint8[] frame
