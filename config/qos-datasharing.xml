<?xml version="1.0" encoding="UTF-8" ?>
<!-- VARIANT for `tribo bench latency --qos config/qos-datasharing.xml`: builtin transports as qos-shm.xml, and
     data-sharing delivery for the two 1 kHz topics (zero copy between processes on this host). Everything else is config/qos.xml.
     tribo QoS: the one place where QoS is set. Profile names are constants in dds/include/tribo/dds/topics.hpp.
     1 kHz topics (MachineState, MachineCommand: one sample per machine and tick): best effort, keep last 1, preallocated. MachineCommand has a
     3 ms deadline (the plant's ownership passes to a standby controller on it); MachineState has none: Fast DDS
     restarts a deadline's timer at every sample by waking its event thread, which cost the loop a quarter of
     its median latency, and the controller's own watchdog thread detects a silent plant (docs/timing.md).
     ControllerStatusBatch: reliable, keep all, deep enough that the monitor loses nothing; written outside the cycle;
     a standby controller and `tribo enable` read only the newest, best effort.
     FrictionProfile, ControllerConfig: reliable, transient local, so a late monitor learns them. -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <!-- UDP only: after a kill -9 the shared-memory transport delayed the next match by seconds (DESIGN.md),
           which would slow a plant swap. -->
      <transport_descriptor>
        <transport_id>tribo_udp</transport_id>
        <type>UDPv4</type>
        <receiveBufferSize>4194304</receiveBufferSize>  <!-- as in qos.xml: several machines' status -->
      </transport_descriptor>
    </transport_descriptors>

    <participant profile_name="tribo_participant" is_default_profile="true">
      <rtps>
        <useBuiltinTransports>true</useBuiltinTransports>
        <!-- Discovery: a new peer (a swapped-in plant, `tribo enable`, a late monitor) announces itself 10 times
             50 ms apart instead of 5 times 100 ms apart; a missed announcement is repeated after 1 s instead of
             3 s. `tribo enable controller` against a running loop took 0.33, 0.76 and 2.56 s before, 0.27-0.31 s
             in six runs after. -->
        <builtin>
          <discovery_config>
            <initialAnnouncements>
              <count>10</count>
              <period><sec>0</sec><nanosec>50000000</nanosec></period>
            </initialAnnouncements>
            <leaseAnnouncement><sec>1</sec><nanosec>0</nanosec></leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>

    <data_writer profile_name="tribo_cyclic_writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <!-- one instance per machine (every axis of a tick in one sample, up to 64 axes); 8 machines per domain -->
        <resourceLimitsQos>
          <max_samples>8</max_samples>
          <max_instances>8</max_instances>
          <max_samples_per_instance>1</max_samples_per_instance>
          <allocated_samples>8</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <data_sharing><kind>AUTOMATIC</kind></data_sharing>
        <publishMode><kind>SYNCHRONOUS</kind></publishMode>
      </qos>
      <historyMemoryPolicy>PREALLOCATED</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="tribo_cyclic_reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <!-- one instance per machine (every axis of a tick in one sample, up to 64 axes); 8 machines per domain -->
        <resourceLimitsQos>
          <max_samples>8</max_samples>
          <max_instances>8</max_instances>
          <max_samples_per_instance>1</max_samples_per_instance>
          <allocated_samples>8</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <data_sharing><kind>AUTOMATIC</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED</historyMemoryPolicy>
    </data_reader>
    <!-- MachineCommand: as the cyclic topics, with exclusive ownership: the plant applies the commands of the
         strongest live writer (controller.role active, then standby); a writer that misses the deadline loses
         the instance to the next one. -->
    <data_writer profile_name="tribo_command_writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <!-- one instance per machine (every axis of a tick in one sample, up to 64 axes); 8 machines per domain -->
        <resourceLimitsQos>
          <max_samples>8</max_samples>
          <max_instances>8</max_instances>
          <max_samples_per_instance>1</max_samples_per_instance>
          <allocated_samples>8</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <ownership><kind>EXCLUSIVE</kind></ownership>
        <durability><kind>VOLATILE</kind></durability>
        <deadline><period><sec>0</sec><nanosec>3000000</nanosec></period></deadline>
        <data_sharing><kind>AUTOMATIC</kind></data_sharing>
        <publishMode><kind>SYNCHRONOUS</kind></publishMode>
      </qos>
      <historyMemoryPolicy>PREALLOCATED</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="tribo_command_reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <!-- one instance per machine (every axis of a tick in one sample, up to 64 axes); 8 machines per domain -->
        <resourceLimitsQos>
          <max_samples>8</max_samples>
          <max_instances>8</max_instances>
          <max_samples_per_instance>1</max_samples_per_instance>
          <allocated_samples>8</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <ownership><kind>EXCLUSIVE</kind></ownership>
        <durability><kind>VOLATILE</kind></durability>
        <deadline><period><sec>0</sec><nanosec>3000000</nanosec></period></deadline>
        <data_sharing><kind>AUTOMATIC</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED</historyMemoryPolicy>
    </data_reader>

    <data_writer profile_name="tribo_record_writer">
      <topic>
        <historyQos><kind>KEEP_ALL</kind></historyQos>
        <resourceLimitsQos>
          <max_samples>160000</max_samples>
          <max_instances>8</max_instances>
          <max_samples_per_instance>20000</max_samples_per_instance>
          <allocated_samples>32</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability>
          <kind>RELIABLE</kind>
          <max_blocking_time><sec>0</sec><nanosec>100000000</nanosec></max_blocking_time>
        </reliability>
        <durability><kind>VOLATILE</kind></durability>
        <publishMode><kind>SYNCHRONOUS</kind></publishMode>
      </qos>
      <times>
        <heartbeatPeriod><sec>0</sec><nanosec>100000000</nanosec></heartbeatPeriod>
      </times>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="tribo_record_reader">
      <topic>
        <historyQos><kind>KEEP_ALL</kind></historyQos>
        <resourceLimitsQos>
          <max_samples>160000</max_samples>
          <max_instances>8</max_instances>
          <max_samples_per_instance>20000</max_samples_per_instance>
          <allocated_samples>32</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>

    <!-- ControllerStatusBatch as a standby controller and `tribo enable` read it: the newest only, best effort. A
         reliable reader in a controller (its receive thread runs at SCHED_FIFO on the loop's CPU) takes part in the
         status writer's repairs: in the one-hour soaks a controller's status went on costing both directions of the
         loop several ms in every 100 (the status writer's heartbeat), longer each time, until the writer's process
         ended (docs/testing.md). -->
    <data_reader profile_name="tribo_sampled_reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>8</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>
    <data_writer profile_name="tribo_latched_writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <!-- per axis and role: two profiles and one configuration for each of up to 64 axes -->
        <resourceLimitsQos>
          <max_samples>128</max_samples>
          <max_instances>128</max_instances>
          <max_samples_per_instance>1</max_samples_per_instance>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
    </data_writer>
    <data_reader profile_name="tribo_latched_reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <!-- per axis and role: two profiles and one configuration for each of up to 64 axes -->
        <resourceLimitsQos>
          <max_samples>128</max_samples>
          <max_instances>128</max_instances>
          <max_samples_per_instance>1</max_samples_per_instance>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
    </data_reader>
    <data_writer profile_name="tribo_request_writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>16</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
      <!-- a request written before the reader has matched back is repaired at the next heartbeat: keep it short
           (the default, 3 s, made `tribo enable` time out) -->
      <times>
        <heartbeatPeriod><sec>0</sec><nanosec>50000000</nanosec></heartbeatPeriod>
      </times>
    </data_writer>
    <data_reader profile_name="tribo_request_reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>16</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
    </data_reader>
  </profiles>
</dds>
