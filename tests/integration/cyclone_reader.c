/* Another vendor's DDS reads tribo (issue 18, item 3): Cyclone DDS, with the types its idlc generated from
 * idl/tribo.idl at build time, subscribes to the plant's state and the controller's status on tribo's domain and
 * prints what it read, one line per sample, for the test to compare with record.csv:
 *   state <MachineState.seq> <axis 0 position_m>
 *   status <ControllerTick.seq> <axis> <c_hat>
 * Usage: tribo-test-cyclone DOMAIN SECONDS. Exits 1 if it read nothing of either topic. */
#include <dds/dds.h>
#include <stdio.h>
#include <stdlib.h>

#include "tribo.h"

#define MAX_SAMPLES 64

static dds_entity_t reader_of(dds_entity_t participant, const dds_topic_descriptor_t* type, const char* name) {
  const dds_entity_t topic = dds_create_topic(participant, type, name, NULL, NULL);
  if (topic < 0) {
    fprintf(stderr, "cyclone: cannot create topic %s: %s\n", name, dds_strretcode(-topic));
    exit(2);
  }
  dds_qos_t* qos = dds_create_qos();
  dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, 256); /* best effort, volatile: matches every tribo writer */
  const dds_entity_t reader = dds_create_reader(participant, topic, qos, NULL);
  dds_delete_qos(qos);
  if (reader < 0) {
    fprintf(stderr, "cyclone: cannot create a reader of %s: %s\n", name, dds_strretcode(-reader));
    exit(2);
  }
  return reader;
}

int main(int argc, char** argv) {
  setvbuf(stdout, NULL, _IOLBF, 0); /* whole lines: stdout and stderr share the test's log */
  if (argc != 3) {
    fprintf(stderr, "usage: %s DOMAIN SECONDS\n", argv[0]);
    return 2;
  }
  const dds_entity_t participant = dds_create_participant((dds_domainid_t)atoi(argv[1]), NULL, NULL);
  if (participant < 0) {
    fprintf(stderr, "cyclone: cannot create a participant: %s\n", dds_strretcode(-participant));
    return 2;
  }
  const dds_entity_t states = reader_of(participant, &tribo_msg_MachineState_desc, "tribo/machine_state");
  const dds_entity_t status = reader_of(participant, &tribo_msg_ControllerStatusBatch_desc, "tribo/controller_status");
  const dds_entity_t waitset = dds_create_waitset(participant);
  const dds_entity_t on_state = dds_create_readcondition(states, DDS_ANY_STATE);
  const dds_entity_t on_status = dds_create_readcondition(status, DDS_ANY_STATE);
  dds_waitset_attach(waitset, on_state, states);
  dds_waitset_attach(waitset, on_status, status);

  const dds_time_t end = dds_time() + (dds_time_t)(atof(argv[2]) * 1e9);
  long state_count = 0, status_count = 0;
  void* samples[MAX_SAMPLES];
  dds_sample_info_t infos[MAX_SAMPLES];
  while (dds_time() < end) {
    dds_waitset_wait_until(waitset, NULL, 0, end);
    samples[0] = NULL; /* loaned */
    int n = dds_take(states, samples, infos, MAX_SAMPLES, MAX_SAMPLES);
    for (int i = 0; i < n; ++i) {
      const tribo_msg_MachineState* s = samples[i];
      if (!infos[i].valid_data || s->axes._length == 0) continue;
      printf("state %llu %.17g\n", (unsigned long long)s->seq, s->axes._buffer[0].position_m);
      ++state_count;
    }
    if (n > 0) dds_return_loan(states, samples, n);
    samples[0] = NULL;
    n = dds_take(status, samples, infos, MAX_SAMPLES, MAX_SAMPLES);
    for (int i = 0; i < n; ++i) {
      const tribo_msg_ControllerStatusBatch* b = samples[i];
      if (!infos[i].valid_data) continue;
      uint32_t row = 0;
      for (uint32_t t = 0; t < b->ticks._length; ++t) {
        const tribo_msg_ControllerTick* tick = &b->ticks._buffer[t];
        for (uint32_t a = 0; a < tick->axis_count && row < b->axes._length; ++a, ++row) {
          printf("status %llu %u %.17g\n", (unsigned long long)tick->seq, b->axes._buffer[row].axis,
                 b->axes._buffer[row].c_hat);
          ++status_count;
        }
      }
    }
    if (n > 0) dds_return_loan(status, samples, n);
  }
  fflush(stdout);
  fprintf(stderr, "cyclone: %ld states, %ld status rows\n", state_count, status_count);
  dds_delete(participant);
  return state_count > 0 && status_count > 0 ? 0 : 1;
}
