#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

/* Implemented in Rust (src/ffi.rs): receives the formatted message. */
void fmi_import_log_message(void *env, const char *instance, int status, const char *category, const char *message);

/* The fmi2CallbackLogger handed to FMUs: formats with vsnprintf, as masters do. */
void fmi_import_logger(void *env, const char *instance, int status, const char *category, const char *format, ...) {
    char stack[1024];
    va_list args;
    va_start(args, format);
    int n = vsnprintf(stack, sizeof stack, format ? format : "", args);
    va_end(args);
    if (n < 0) {
        fmi_import_log_message(env, instance, status, category, "(unformattable log message)");
        return;
    }
    if ((size_t)n < sizeof stack) {
        fmi_import_log_message(env, instance, status, category, stack);
        return;
    }
    char *heap = malloc((size_t)n + 1);
    if (!heap) {
        fmi_import_log_message(env, instance, status, category, stack);
        return;
    }
    va_start(args, format);
    vsnprintf(heap, (size_t)n + 1, format, args);
    va_end(args);
    fmi_import_log_message(env, instance, status, category, heap);
    free(heap);
}
