/*
 * kc_state.c -- FMU state: save, restore, serialise, deserialise.
 *
 * A state is a header (with the clock) followed by the model data bytes.  The
 * checksum of a serialised state covers every other byte, so that corrupted
 * bytes are rejected instead of becoming the instance's state (e.g. an
 * all-zero random generator); in-memory states (GetFMUstate) do not need
 * one.
 */
#include <stdlib.h>
#include <string.h>

#include "kc_glue.h"

#define KC_STATE_MAGIC 0x4b435332u /* "KCS2" */

typedef struct {
    uint32_t magic;
    uint32_t data_size;
    char guid[64];
    uint64_t checksum; /* serialised: FNV-1a 64 of all other bytes of the state; else 0 */
    Clock clock;
} StateHeader;

size_t kc_state_size(const Instance *inst) { return sizeof(StateHeader) + inst->spec->data_size; }

/* FNV-1a 64 of every byte of a state but the checksum field itself */
static uint64_t state_checksum(const unsigned char *buffer, size_t size) {
    uint64_t hash = UINT64_C(0xcbf29ce484222325); /* FNV-1a 64 offset basis */
    size_t i;
    for (i = 0; i < size; i++) {
        if (i == offsetof(StateHeader, checksum)) i = offsetof(StateHeader, clock);
        hash ^= buffer[i];
        hash *= UINT64_C(0x100000001b3); /* FNV 64 prime */
    }
    return hash;
}

/* Does `buffer` (of kc_state_size bytes) hold a state of this unit (and, for
 * serialised bytes, an intact one)? */
static int state_intact(Instance *inst, const unsigned char *buffer, int serialised,
                        const char *function) {
    StateHeader header;
    memcpy(&header, buffer, sizeof header);
    if (header.magic != KC_STATE_MAGIC || header.data_size != inst->spec->data_size ||
        strncmp(header.guid, inst->spec->guid, sizeof header.guid) != 0) {
        kc_error(inst, function, "state does not belong to %s (GUID %s)", inst->spec->identifier,
                 inst->spec->guid);
        return 0;
    }
    if (serialised && header.checksum != state_checksum(buffer, kc_state_size(inst))) {
        kc_error(inst, function, "state bytes are corrupted (checksum mismatch)");
        return 0;
    }
    if (header.clock.mode < MODE_INSTANTIATED || header.clock.mode > MODE_ERROR ||
        header.clock.good_mode < MODE_INSTANTIATED || header.clock.good_mode >= MODE_ERROR) {
        kc_error(inst, function, "state holds an invalid mode %d (%d)", header.clock.mode,
                 header.clock.good_mode);
        return 0;
    }
    return 1;
}

static void write_state(const Instance *inst, unsigned char *buffer) {
    StateHeader header;
    memset(&header, 0, sizeof header);
    header.magic = KC_STATE_MAGIC;
    header.data_size = (uint32_t)inst->spec->data_size;
    strncpy(header.guid, inst->spec->guid, sizeof header.guid - 1);
    header.clock = inst->clock;
    memcpy(buffer, &header, sizeof header);
    memcpy(buffer + sizeof header, inst->data, inst->spec->data_size);
}

/* Do the fixed parameters in `other` equal those of the instance's data? */
static int parameters_equal(const Instance *inst, const unsigned char *other) {
    size_t i;
    for (i = 0; i < inst->spec->n_variables; i++) {
        const KcVariable *v = &inst->spec->variables[i];
        size_t size = v->type == KC_REAL     ? sizeof(double)
                      : v->type == KC_STRING ? (size_t)KC_STRING_MAX
                                             : sizeof(int);
        if (v->kind != KC_PARAMETER) continue;
        if (memcmp(inst->data + v->offset, other + v->offset, size) != 0) return 0;
    }
    return 1;
}

static KcStatus read_state(Instance *inst, const unsigned char *buffer, const char *function) {
    StateHeader header;
    int needs_resources;
    const unsigned char *previous;
    if (!state_intact(inst, buffer, 0, function)) return KC_STATUS_ERROR;
    memcpy(&header, buffer, sizeof header);
    memcpy(inst->scratch, inst->data, inst->spec->data_size);
    previous = inst->scratch;
    memcpy(inst->data, buffer + sizeof header, inst->spec->data_size);
    inst->clock = header.clock;
    /* a state captured in the error mode resumes in the mode the error
     * interrupted: the failed call changed no data (an error before the end of
     * initialisation must not resume as an initialised, stepping instance) */
    if (inst->clock.mode == MODE_ERROR) inst->clock.mode = inst->clock.good_mode;
    needs_resources =
        inst->clock.mode == MODE_STEP_COMPLETE || inst->clock.mode == MODE_TERMINATED;
    if (needs_resources && !(inst->resources && parameters_equal(inst, previous))) {
        /* resources (e.g. tables read from files) follow from the fixed
         * parameters, which the restored data define */
        int mode = inst->clock.mode;
        if (!kc_prepare_resources(inst, function)) return KC_STATUS_ERROR;
        inst->clock.mode = mode;
        /* prepare() may initialise states from start values: restore again */
        memcpy(inst->data, buffer + sizeof header, inst->spec->data_size);
    } else if (!needs_resources && inst->resources) {
        if (inst->spec->release) inst->spec->release(inst->resources);
        inst->resources = NULL;
    }
    inst->clock.outputs_stale = 1;
    inst->resources_current = 0; /* the data changed under them */
    return KC_STATUS_OK;
}

KcStatus kc_get_state(Instance *inst, const char *function, void **state) {
    unsigned char *buffer;
    if (!state) return kc_error(inst, function, "null FMUstate pointer");
    buffer = (unsigned char *)*state;
    if (!buffer) {
        buffer = (unsigned char *)malloc(kc_state_size(inst));
        if (!buffer) return kc_error(inst, function, "out of memory");
    }
    write_state(inst, buffer);
    *state = buffer;
    return KC_STATUS_OK;
}

KcStatus kc_set_state(Instance *inst, const char *function, const void *state) {
    if (!state) return kc_error(inst, function, "null FMUstate");
    return read_state(inst, (const unsigned char *)state, function);
}

void kc_free_state(void **state) {
    if (state) {
        free(*state);
        *state = NULL;
    }
}

KcStatus kc_serialized_state_size(Instance *inst, const char *function, const void *state,
                                  size_t *size) {
    if (!state || !size) return kc_error(inst, function, "null argument");
    *size = kc_state_size(inst);
    return KC_STATUS_OK;
}

KcStatus kc_serialize_state(Instance *inst, const char *function, const void *state,
                            unsigned char out[], size_t size) {
    uint64_t checksum;
    if (!state || !out) return kc_error(inst, function, "null argument");
    if (size < kc_state_size(inst))
        return kc_error(inst, function, "buffer of %zu bytes, need %zu", size,
                        kc_state_size(inst));
    checksum = state_checksum((const unsigned char *)state, kc_state_size(inst));
    memcpy(out, state, kc_state_size(inst));
    memcpy(out + offsetof(StateHeader, checksum), &checksum, sizeof checksum);
    return KC_STATUS_OK;
}

KcStatus kc_deserialize_state(Instance *inst, const char *function, const unsigned char bytes[],
                              size_t size, void **state) {
    unsigned char *buffer;
    if (!bytes || !state) return kc_error(inst, function, "null argument");
    if (size != kc_state_size(inst))
        return kc_error(inst, function, "serialised state of %zu bytes, expected %zu", size,
                        kc_state_size(inst));
    if (!state_intact(inst, bytes, 1, function)) return KC_STATUS_ERROR;
    buffer = (unsigned char *)*state;
    if (!buffer) {
        buffer = (unsigned char *)malloc(size);
        if (!buffer) return kc_error(inst, function, "out of memory");
    }
    memcpy(buffer, bytes, size);
    *state = buffer;
    return KC_STATUS_OK;
}
