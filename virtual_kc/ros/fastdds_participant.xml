<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS participant profile of the virtual_kc rig and replay processes (virtual_kc/ros/discovery.py).

  It changes one thing: the participant's discovery (built-in) writers send from Fast DDS's
  asynchronous sender thread instead of the calling thread.

  Why: Fast DDS 2.14 (ROS 2 Jazzy) sends a new participant's first discovery announcement
  before it starts listening (RTPSParticipantImpl::enable: announce, then register the
  receivers). A participant that was already running answers within a fraction of a millisecond,
  and that answer is often lost (about 4 times in 10 on this 2-core machine). The new participant
  then learns of the old one only with the old one's next periodic announcement, up to 3 s later,
  so a test bench started before the rig could miss a short run. Sent from the sender thread, the
  first announcement almost always leaves after the receivers are registered and the answer is
  received (measured here: about 1 start in 200 still loses it, instead of 1 in 3).

  The element is the participant-level throughput controller, which Fast DDS 2.x reads as "make
  the built-in writers asynchronous" (PDP::create_builtin_writer_attributes). The limit is set
  high enough (about 4 GB per 1 ms period) to never throttle anything. User data writers are not
  affected: rmw_fastrtps creates them synchronous.

  Applied only when the user has no Fast DDS profile of their own (see discovery.py).
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="virtual_kc_participant" is_default_profile="true">
    <rtps>
      <throughputController>
        <bytesPerPeriod>4294967294</bytesPerPeriod>
        <periodMillisecs>1</periodMillisecs>
      </throughputController>
    </rtps>
  </participant>
</profiles>
