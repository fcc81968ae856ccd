/* kc_log.c -- messages to the master's logger and the error mode (see kc_glue.h). */
#include <stdarg.h>
#include <stdio.h>

#include "kc_glue.h"

int kc_fail(KcError *err, const char *fmt, ...) {
    va_list args;
    va_start(args, fmt);
    vsnprintf(err->message, sizeof err->message, fmt, args);
    va_end(args);
    return 1;
}

const char *kc_mode_name(int mode) {
    switch (mode) {
    case MODE_INSTANTIATED: return "instantiated";
    case MODE_INITIALIZATION: return "initializationMode";
    case MODE_STEP_COMPLETE: return "stepComplete";
    case MODE_TERMINATED: return "terminated";
    default: return "error";
    }
}

static void vlog(const KcHost *host, const char *instance_name, KcStatus status,
                 const char *category, const char *fmt, va_list args) {
    char buffer[KC_ERR_MAX + 256];
    if (!host->callback) return;
    vsnprintf(buffer, sizeof buffer, fmt, args);
    host->emit(host, instance_name ? instance_name : "?", status, category, buffer);
}

void kc_host_log(const KcHost *host, const char *instance_name, KcStatus status,
                 const char *category, const char *fmt, ...) {
    va_list args;
    va_start(args, fmt);
    vlog(host, instance_name, status, category, fmt, args);
    va_end(args);
}

void kc_log(const Instance *inst, KcStatus status, const char *category, const char *fmt, ...) {
    va_list args;
    if (!inst) return;
    if (status == KC_STATUS_OK && !inst->logging_on) return;
    va_start(args, fmt);
    vlog(&inst->host, inst->name, status, category, fmt, args);
    va_end(args);
}

KcStatus kc_error(Instance *inst, const char *function, const char *fmt, ...) {
    char buffer[KC_ERR_MAX];
    va_list args;
    va_start(args, fmt);
    vsnprintf(buffer, sizeof buffer, fmt, args);
    va_end(args);
    kc_log(inst, KC_STATUS_ERROR, "logStatusError", "%s: %s", function, buffer);
    if (inst->clock.mode != MODE_ERROR) inst->clock.good_mode = inst->clock.mode;
    inst->clock.mode = MODE_ERROR;
    return KC_STATUS_ERROR;
}

int kc_mode_allows(Instance *inst, const char *function, int allowed) {
    if (allowed & (1 << inst->clock.mode)) return 1;
    kc_error(inst, function, "not allowed in state %s", kc_mode_name(inst->clock.mode));
    return 0;
}
