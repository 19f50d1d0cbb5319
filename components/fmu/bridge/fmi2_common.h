/*
 * fmi2_common.h -- helpers shared by the loader (fmi2_loader.c) and the
 * bridge (fmi2_bridge.c).  Header only, no Python: logging through the FMI
 * logger, file: URIs, bounded file reads and the Python runtime config
 * (resources/python.cfg or the file named by $IDOBFUZZY_PYTHON; format in
 * components/fmu/python_runtime.py).
 */
#ifndef IDOBFUZZY_FMI2_COMMON_H
#define IDOBFUZZY_FMI2_COMMON_H

#include <errno.h>
#include <fcntl.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "fmi2Functions.h"

#define CM_ENV_VAR "IDOBFUZZY_PYTHON"
#define CM_CONFIG_NAME "python.cfg"
#define CM_MAX_FILE (64 * 1024) /* no file the FMU reads is larger */
#define CM_MAX_PATHS 64         /* module search path entries */

/* How to point the FMU at a Python: appended to every "Python missing" log. */
#define CM_HINT                                                                 \
    "To use another CPython " IDOBFUZZY_PY_VERSION " with numpy and pythonfmu, " \
    "write its config with `python" IDOBFUZZY_PY_VERSION                         \
    " <FMU>/resources/write_python_cfg.py > python.cfg` and set the "            \
    "environment variable " CM_ENV_VAR "=/path/to/python.cfg."

static inline char *cm_strdup(const char *s)
{
    size_t n = strlen(s ? s : "");
    char *r = (char *)malloc(n + 1);
    if (r) memcpy(r, s ? s : "", n + 1);
    return r;
}

static inline char *cm_vfmt(const char *fmt, va_list ap)
{
    va_list copy;
    va_copy(copy, ap);
    int n = vsnprintf(NULL, 0, fmt, copy);
    va_end(copy);
    if (n < 0) return NULL;
    char *buf = (char *)malloc((size_t)n + 1);
    if (buf) vsnprintf(buf, (size_t)n + 1, fmt, ap);
    return buf;
}

static inline char *cm_fmt(const char *fmt, ...) __attribute__((format(printf, 1, 2)));
static inline char *cm_fmt(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    char *r = cm_vfmt(fmt, ap);
    va_end(ap);
    return r;
}

static inline const char *cm_category(int status)
{
    switch (status) {
    case fmi2Warning: return "logStatusWarning";
    case fmi2Discard: return "logStatusDiscard";
    case fmi2Error: return "logStatusError";
    case fmi2Fatal: return "logStatusFatal";
    default: return "logAll";
    }
}

/* Send one message to the FMI logger (if any).  The logger's message is a
 * printf format, so '%' is doubled. */
static inline void cm_log(fmi2CallbackLogger logger, fmi2ComponentEnvironment env,
                          const char *name, fmi2Status status, const char *category,
                          const char *msg)
{
    if (!logger) return;
    if (!msg) msg = "";
    if (!category) category = cm_category(status);
    if (!name) name = "";
    if (!strchr(msg, '%')) {
        logger(env, name, status, category, msg);
        return;
    }
    size_t n = strlen(msg), extra = 0;
    for (size_t i = 0; i < n; i++) extra += (msg[i] == '%');
    char *esc = (char *)malloc(n + extra + 1);
    if (!esc) {
        logger(env, name, status, category, "(out of memory formatting message)");
        return;
    }
    char *o = esc;
    for (size_t i = 0; i < n; i++) {
        *o++ = msg[i];
        if (msg[i] == '%') *o++ = '%';
    }
    *o = '\0';
    logger(env, name, status, category, esc);
    free(esc);
}

static inline void cm_logf(fmi2CallbackLogger logger, fmi2ComponentEnvironment env,
                           const char *name, fmi2Status status, const char *fmt, ...)
    __attribute__((format(printf, 5, 6)));
static inline void cm_logf(fmi2CallbackLogger logger, fmi2ComponentEnvironment env,
                           const char *name, fmi2Status status, const char *fmt, ...)
{
    if (!logger) return;
    va_list ap;
    va_start(ap, fmt);
    char *m = cm_vfmt(fmt, ap);
    va_end(ap);
    cm_log(logger, env, name, status, NULL, m ? m : fmt);
    free(m);
}

static inline int cm_hexval(char ch)
{
    if (ch >= '0' && ch <= '9') return ch - '0';
    if (ch >= 'a' && ch <= 'f') return ch - 'a' + 10;
    if (ch >= 'A' && ch <= 'F') return ch - 'A' + 10;
    return -1;
}

/* file:///a/b%20c/ -> /a/b c   (also file:/a, file://localhost/a, plain paths) */
static inline char *cm_uri_to_path(const char *uri)
{
    const char *p = uri;
    const char *prefix_host = NULL;
    if (strncmp(p, "file:", 5) == 0) {
        p += 5;
        if (strncmp(p, "//", 2) == 0) {
            p += 2;
            if (strncmp(p, "localhost/", 10) == 0) p += 9;
            else if (*p != '/') prefix_host = "//"; /* file://host/share */
        }
    }
    size_t n = strlen(p);
    char *out = (char *)malloc(n + 3);
    if (!out) return NULL;
    char *o = out;
    if (prefix_host) {
        *o++ = '/';
        *o++ = '/';
    }
    for (size_t i = 0; i < n; i++) {
        int h1, h2;
        if (p[i] == '%' && i + 2 < n && (h1 = cm_hexval(p[i + 1])) >= 0 &&
            (h2 = cm_hexval(p[i + 2])) >= 0) {
            *o++ = (char)(h1 * 16 + h2);
            i += 2;
        } else {
            *o++ = p[i];
        }
    }
    *o = '\0';
    size_t len = strlen(out); /* strip trailing slashes (keep "/") */
    while (len > 1 && out[len - 1] == '/') out[--len] = '\0';
    return out;
}

/* Read a regular file of at most CM_MAX_FILE bytes (never blocks: a FIFO or
 * device is refused).  Returns a NUL-terminated buffer or NULL with a reason
 * in err. */
static inline char *cm_read_file(const char *path, char *err, size_t errlen)
{
    int fd = open(path, O_RDONLY | O_NONBLOCK | O_CLOEXEC);
    if (fd < 0) {
        snprintf(err, errlen, "%s", strerror(errno));
        return NULL;
    }
    struct stat st;
    if (fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
        snprintf(err, errlen, "not a regular file");
        close(fd);
        return NULL;
    }
    if (st.st_size > CM_MAX_FILE) {
        snprintf(err, errlen, "larger than %d bytes", CM_MAX_FILE);
        close(fd);
        return NULL;
    }
    char *buf = (char *)malloc((size_t)st.st_size + 1);
    if (!buf) {
        snprintf(err, errlen, "out of memory");
        close(fd);
        return NULL;
    }
    size_t got = 0;
    for (int tries = 0; got < (size_t)st.st_size && tries < 1000; tries++) {
        ssize_t r = read(fd, buf + got, (size_t)st.st_size - got);
        if (r < 0 && errno == EINTR) continue;
        if (r <= 0) break;
        got += (size_t)r;
    }
    close(fd);
    buf[got] = '\0';
    return buf;
}

static inline int cm_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n'; }

/* dir/name, surrounding white space stripped; NULL if missing or empty. */
static inline char *cm_read_stripped(const char *dir, const char *name)
{
    char err[128];
    char *path = cm_fmt("%s/%s", dir, name);
    if (!path) return NULL;
    char *text = cm_read_file(path, err, sizeof err);
    free(path);
    if (!text) return NULL;
    char *s = text;
    while (cm_space(*s)) s++;
    size_t len = strlen(s);
    while (len > 0 && cm_space(s[len - 1])) s[--len] = '\0';
    char *r = len ? cm_strdup(s) : NULL;
    free(text);
    return r;
}

/* The parsed Python runtime config.  Strings point into `text`. */
typedef struct {
    char *text;
    char *source;   /* file it came from */
    int from_env;   /* named by $IDOBFUZZY_PYTHON */
    const char *version, *libpython, *home, *executable; /* executable optional */
    const char *paths[CM_MAX_PATHS];
    int npaths;
} CmRuntime;

static inline void cm_runtime_free(CmRuntime *cfg)
{
    free(cfg->text);
    free(cfg->source);
    memset(cfg, 0, sizeof *cfg);
}

/* Where the config comes from: $IDOBFUZZY_PYTHON if set, else
 * <resdir>/python.cfg.  NULL if neither is available. */
static inline char *cm_runtime_source(const char *resdir, int *from_env)
{
    const char *env = getenv(CM_ENV_VAR);
    *from_env = env && *env;
    if (*from_env) return cm_strdup(env);
    if (!resdir) return NULL;
    return cm_fmt("%s/%s", resdir, CM_CONFIG_NAME);
}

/* Read and check the config; 0 on success, else -1 with a message in err
 * (what is wrong, in which file). */
static inline int cm_runtime_load(const char *resdir, CmRuntime *cfg, char *err, size_t errlen)
{
    char why[256];
    memset(cfg, 0, sizeof *cfg);
    cfg->source = cm_runtime_source(resdir, &cfg->from_env);
    if (!cfg->source) {
        snprintf(err, errlen, "no Python runtime is recorded: no resource location was "
                 "given and %s is not set", CM_ENV_VAR);
        return -1;
    }
    const char *origin = cfg->from_env ? " (named by " CM_ENV_VAR ")" : "";
    cfg->text = cm_read_file(cfg->source, why, sizeof why);
    if (!cfg->text) {
        snprintf(err, errlen, "cannot read the Python runtime config %s%s: %s",
                 cfg->source, origin, why);
        cm_runtime_free(cfg);
        return -1;
    }
    char *line = cfg->text;
    int number = 0;
    while (line && *line) {
        char *next = strchr(line, '\n');
        if (next) *next++ = '\0';
        number++;
        size_t len = strlen(line);
        if (len && line[len - 1] == '\r') line[--len] = '\0';
        char *eq = strchr(line, '=');
        char *k = line;
        while (cm_space(*k)) k++;
        if (*k && *k != '#') {
            if (!eq) {
                snprintf(err, errlen, "%s%s line %d: expected key=value", cfg->source,
                         origin, number);
                cm_runtime_free(cfg);
                return -1;
            }
            char *kend = eq;
            while (kend > k && cm_space(kend[-1])) kend--;
            *kend = '\0';
            const char *value = eq + 1;
            if (strcmp(k, "version") == 0) cfg->version = value;
            else if (strcmp(k, "libpython") == 0) cfg->libpython = value;
            else if (strcmp(k, "home") == 0) cfg->home = value;
            else if (strcmp(k, "executable") == 0) cfg->executable = value;
            else if (strcmp(k, "path") == 0) {
                if (cfg->npaths >= CM_MAX_PATHS) {
                    snprintf(err, errlen, "%s%s: more than %d path entries", cfg->source,
                             origin, CM_MAX_PATHS);
                    cm_runtime_free(cfg);
                    return -1;
                }
                if (*value) cfg->paths[cfg->npaths++] = value;
            } /* other keys: ignored (later versions may add some) */
        }
        line = next;
    }
    const char *missing = !cfg->version || !*cfg->version ? "version"
                          : !cfg->libpython || !*cfg->libpython ? "libpython"
                          : !cfg->home || !*cfg->home ? "home"
                          : cfg->npaths == 0 ? "path" : NULL;
    if (missing) {
        snprintf(err, errlen, "the Python runtime config %s%s has no '%s=' line", cfg->source,
                 origin, missing);
        cm_runtime_free(cfg);
        return -1;
    }
    if (strcmp(cfg->version, IDOBFUZZY_PY_VERSION) != 0) {
        snprintf(err, errlen, "the Python runtime config %s%s is for Python %s, this FMU needs "
                 "Python %s", cfg->source, origin, cfg->version, IDOBFUZZY_PY_VERSION);
        cm_runtime_free(cfg);
        return -1;
    }
    return 0;
}

/* Does a Py_GetVersion() string belong to Python "X.Y" (not "X.Y1")? */
static inline int cm_version_matches(const char *full, const char *xy)
{
    size_t n = strlen(xy);
    return full && strncmp(full, xy, n) == 0 && (full[n] < '0' || full[n] > '9');
}

/* Length of the version number at the start of a Py_GetVersion() string
 * ("3.12.1 (main, ...)" -> 6), for printing it with "%.*s". */
static inline int cm_version_len(const char *full)
{
    int n = 0;
    while (full && full[n] && full[n] != ' ' && n < 32) n++;
    return n;
}

#endif /* IDOBFUZZY_FMI2_COMMON_H */
