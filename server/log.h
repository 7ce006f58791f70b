/* log: one line per event on stderr, with a timestamp and a level.
 * Thread-safe (one fprintf per line). Secrets are never passed here. */
#ifndef AVD_LOG_H
#define AVD_LOG_H

#include "config.h"

void avd_log_set_level(avd_log_level level);
void avd_log(avd_log_level level, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

#define avd_error(...) avd_log(AVD_LOG_ERROR, __VA_ARGS__)
#define avd_warn(...) avd_log(AVD_LOG_WARN, __VA_ARGS__)
#define avd_info(...) avd_log(AVD_LOG_INFO, __VA_ARGS__)
#define avd_debug(...) avd_log(AVD_LOG_DEBUG, __VA_ARGS__)

#endif
