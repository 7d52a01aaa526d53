/*
 * fmi2_glue.c -- the FMI 2.0 co-simulation interface, written once for every native model kind.
 *
 * Owns: the instance, the variable tables and values (from resources/model.rcn), the FMI state
 * machine, get/set with causality checks, logging, and the resource reader. The model kind linked
 * with it supplies the model_* callbacks of model.h.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "model.h"

#define RC_MAGIC "RCNF"
#define RC_VERSION 1u
#define RC_MAX_FILE (1u << 30) /* 1 GiB: larger is a corrupt file, not a model */
#define RC_HEADER 24           /* magic, version, n_arrays, crc32 of the rest, zero pad */

typedef struct {
    unsigned char *file;       /* whole resource file (malloc: suitably aligned) */
    double *r_start;           /* [nr] */
    int *i_start, *b_start;    /* [ni], [nb] */
    const char **s_start;      /* [ns], into the file */
    const char **names[4];     /* per type */
    size_t n_vr;               /* max vr + 1 */
    long *vr_index[4];         /* [n_vr] per type: vr -> index or -1 */
} rc_glue;

enum { T_REAL = 0, T_INT = 1, T_BOOL = 2, T_STRING = 3 };
static const char *TYPE_KEY[4] = {"real", "integer", "boolean", "string"};
static const char *TYPE_NAME[4] = {"Real", "Integer", "Boolean", "String"};

/* ------------------------------------------------------------------ logging */

void rc_log(rc_instance *inst, fmi2Status status, const char *fmt, ...) {
    char buf[1024];
    va_list ap;
    size_t k;
    if (inst == NULL || inst->cb == NULL || inst->cb->logger == NULL) return;
    if (!(inst->logging_on || status == fmi2Error || status == fmi2Fatal || status == fmi2Warning)) return;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    /* The logger treats the message as a printf format: no '%' may reach it unescaped, and
     * not every host formats, so replace it rather than doubling it. */
    for (k = 0; buf[k]; k++)
        if (buf[k] == '%') buf[k] = '#';
    inst->cb->logger(inst->cb->componentEnvironment, inst->instance_name, status,
                     status == fmi2Error || status == fmi2Fatal ? "logStatusError" : status == fmi2Warning ? "logStatusWarning" : "logAll", buf);
}

void *rc_calloc(rc_instance *inst, size_t n, size_t size) {
    void *p = calloc(n ? n : 1, size ? size : 1);
    if (p == NULL) rc_log(inst, fmi2Error, "out of memory (%zu x %zu bytes)", n, size);
    return p;
}

void rc_free(rc_instance *inst, void *p) {
    (void)inst;
    free(p);
}

/* ------------------------------------------------------------------ resource file */

static int rd_u32(const unsigned char *p) {
    return (int)((unsigned)p[0] | (unsigned)p[1] << 8 | (unsigned)p[2] << 16 | (unsigned)p[3] << 24);
}

static uint64_t rd_u64(const unsigned char *p) {
    uint64_t v = 0;
    int k;
    for (k = 7; k >= 0; k--) v = v << 8 | p[k];
    return v;
}

/* CRC-32 (IEEE 802.3, reflected, as zlib.crc32) of n bytes. */
static uint32_t crc32(const unsigned char *p, size_t n) {
    uint32_t c = 0xFFFFFFFFu;
    size_t i;
    int k;
    for (i = 0; i < n; i++) {
        c ^= p[i];
        for (k = 0; k < 8; k++) c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
    }
    return c ^ 0xFFFFFFFFu;
}

/* Decode a file:// URI (percent-escapes, optional host "localhost", Windows drive letters). */
static int uri_to_path(const char *uri, char *out, size_t cap) {
    const char *p = uri;
    size_t n = 0;
    if (strncmp(p, "file://", 7) == 0) {
        p += 7;
        if (strncmp(p, "localhost/", 10) == 0) p += 9;
        else if (*p != '/') return -1; /* another host */
    } else if (strncmp(p, "file:", 5) == 0) {
        p += 5;
    } else {
        return -1;
    }
#if defined(_WIN32)
    if (p[0] == '/' && p[1] && p[2] == ':') p++; /* /C:/... -> C:/... */
#endif
    while (*p) {
        char c = *p;
        if (c == '%' && p[1] && p[2]) {
            char hex[3] = {p[1], p[2], 0};
            char *end;
            long v = strtol(hex, &end, 16);
            if (*end) return -1;
            c = (char)v;
            p += 3;
        } else {
            p++;
        }
        if (n + 1 >= cap) return -1;
        out[n++] = c;
    }
    out[n] = 0;
    return 0;
}

static int load_file(rc_instance *inst, const char *location, unsigned char **data, size_t *size) {
    char path[4096];
    FILE *f;
    long len;
    size_t n;
    if (location == NULL || location[0] == 0) {
        rc_log(inst, fmi2Error, "no fmuResourceLocation given: the FMU needs resources/model.rcn");
        return -1;
    }
    if (uri_to_path(location, path, sizeof path - 16) != 0) {
        rc_log(inst, fmi2Error, "fmuResourceLocation '%s' is not a local file URI", location);
        return -1;
    }
    n = strlen(path);
    if (n == 0 || path[n - 1] != '/') path[n++] = '/';
    strcpy(path + n, "model.rcn");
    f = fopen(path, "rb");
    if (f == NULL) {
        rc_log(inst, fmi2Error, "cannot open resource file %s (missing or unreadable resources folder)", path);
        return -1;
    }
    if (fseek(f, 0, SEEK_END) != 0 || (len = ftell(f)) < 0 || fseek(f, 0, SEEK_SET) != 0) {
        fclose(f);
        rc_log(inst, fmi2Error, "cannot read resource file %s", path);
        return -1;
    }
    if ((unsigned long)len > RC_MAX_FILE || len < RC_HEADER) {
        fclose(f);
        rc_log(inst, fmi2Error, "resource file %s is corrupt (size %ld bytes)", path, len);
        return -1;
    }
    *data = (unsigned char *)malloc((size_t)len + 1);
    if (*data == NULL) {
        fclose(f);
        rc_log(inst, fmi2Error, "out of memory reading %s", path);
        return -1;
    }
    n = fread(*data, 1, (size_t)len, f);
    fclose(f);
    if (n != (size_t)len) {
        rc_log(inst, fmi2Error, "resource file %s: short read", path);
        return -1;
    }
    *size = (size_t)len;
    return 0;
}

/* Parse the container in place: payloads stay in the buffer (8-byte aligned by construction). */
static int parse_file(rc_instance *inst, unsigned char *data, size_t size) {
    uint64_t n, k;
    size_t pos = RC_HEADER;
    if (memcmp(data, RC_MAGIC, 4) != 0) {
        rc_log(inst, fmi2Error, "resources/model.rcn is corrupt (bad magic)");
        return -1;
    }
    if ((unsigned)rd_u32(data + 4) != RC_VERSION) {
        rc_log(inst, fmi2Error, "resources/model.rcn has format version %d, this binary reads %u",
               rd_u32(data + 4), RC_VERSION);
        return -1;
    }
    n = rd_u64(data + 8);
    if (n > size / 16) {
        rc_log(inst, fmi2Error, "resources/model.rcn is corrupt (%llu arrays declared)", (unsigned long long)n);
        return -1;
    }
    inst->arrays = (rc_array *)calloc(n ? (size_t)n : 1, sizeof(rc_array));
    if (inst->arrays == NULL) return -1;
    for (k = 0; k < n; k++) {
        int dtype;
        uint64_t name_len, count, bytes;
        rc_array *a = &inst->arrays[k];
        if (size - pos < 16) goto truncated;
        dtype = rd_u32(data + pos);
        name_len = (uint64_t)(unsigned)rd_u32(data + pos + 4);
        count = rd_u64(data + pos + 8);
        pos += 16;
        if (dtype < RC_F64 || dtype > RC_UTF8 || name_len == 0) {
            rc_log(inst, fmi2Error, "resources/model.rcn is corrupt (array %llu: dtype %d)",
                   (unsigned long long)k, dtype);
            return -1;
        }
        if (name_len > size - pos) goto truncated;
        a->name = (const char *)malloc((size_t)name_len + 1);
        if (a->name == NULL) return -1;
        inst->n_arrays = (size_t)k + 1; /* owned from here: freed by free_instance */
        memcpy((char *)a->name, data + pos, (size_t)name_len);
        ((char *)a->name)[name_len] = 0;
        pos += (size_t)((name_len + 7) & ~(uint64_t)7);
        if (pos > size || count > (uint64_t)size) goto truncated;
        bytes = dtype == RC_UTF8 ? count + 1 : 8 * count; /* utf-8: at least one NUL pad byte */
        if (bytes > size - pos) goto truncated;
        if (dtype == RC_UTF8 && data[pos + count] != 0) {
            rc_log(inst, fmi2Error, "resources/model.rcn is corrupt (string array '%s' not terminated)", a->name);
            return -1;
        }
        a->dtype = dtype;
        a->count = (size_t)count;
        a->data = data + pos;
        pos += (size_t)((bytes + 7) & ~(uint64_t)7);
        if (pos > size) goto truncated;
    }
    if (crc32(data + RC_HEADER, size - RC_HEADER) != (uint32_t)rd_u32(data + 16)) {
        rc_log(inst, fmi2Error, "resources/model.rcn is corrupt (checksum mismatch)");
        return -1;
    }
    return 0;
truncated:
    rc_log(inst, fmi2Error, "resources/model.rcn is truncated (array %llu of %llu)",
           (unsigned long long)k + 1, (unsigned long long)n);
    return -1;
}

static const rc_array *find_array(rc_instance *inst, const char *name) {
    size_t k;
    for (k = 0; k < inst->n_arrays; k++)
        if (strcmp(inst->arrays[k].name, name) == 0) return &inst->arrays[k];
    return NULL;
}

static const void *get_array(rc_instance *inst, const char *name, int dtype, size_t expected, size_t *n_out,
                             int optional) {
    const rc_array *a = find_array(inst, name);
    static const char *DT[4] = {"", "float64", "int64", "utf-8"};
    if (a == NULL) {
        if (!optional) rc_log(inst, fmi2Error, "resource array '%s' is missing from resources/model.rcn", name);
        return NULL;
    }
    if (a->dtype != dtype) {
        rc_log(inst, fmi2Error, "resource array '%s' has type %s, expected %s", name, DT[a->dtype], DT[dtype]);
        return NULL;
    }
    if (expected && a->count != expected) {
        rc_log(inst, fmi2Error, "resource array '%s' has %zu elements, expected %zu", name, a->count, expected);
        return NULL;
    }
    if (n_out) *n_out = a->count;
    return a->data;
}

const double *rc_f64(rc_instance *inst, const char *name, size_t expected, size_t *n_out) {
    return (const double *)get_array(inst, name, RC_F64, expected, n_out, 0);
}

const double *rc_f64_opt(rc_instance *inst, const char *name, size_t *n_out) {
    return (const double *)get_array(inst, name, RC_F64, 0, n_out, 1);
}

const int64_t *rc_i64(rc_instance *inst, const char *name, size_t expected, size_t *n_out) {
    return (const int64_t *)get_array(inst, name, RC_I64, expected, n_out, 0);
}

/* utf-8 payloads are NUL-terminated in the file (checked by parse_file). */
const char *rc_utf8(rc_instance *inst, const char *name) {
    return (const char *)get_array(inst, name, RC_UTF8, 0, NULL, 0);
}

/* Split a NUL-separated utf-8 list of exactly n entries. */
static const char **split_list(rc_instance *inst, const char *key, size_t n) {
    const rc_array *a = find_array(inst, key);
    const char **out;
    const char *p, *end;
    size_t k = 0;
    if (a == NULL || a->dtype != RC_UTF8) {
        rc_log(inst, fmi2Error, "resource array '%s' is missing from resources/model.rcn", key);
        return NULL;
    }
    out = (const char **)calloc(n ? n : 1, sizeof(char *));
    if (out == NULL) return NULL;
    p = (const char *)a->data;
    end = p + a->count;
    if (n == 0) return out;
    while (k < n) {
        out[k++] = p;
        while (p < end && *p) p++;
        if (p >= end) break;
        p++;
    }
    if (k != n || p < end) {
        rc_log(inst, fmi2Error, "resource array '%s' has the wrong number of entries (expected %zu)", key, n);
        free(out);
        return NULL;
    }
    return out;
}

/* Build one type's variable table. */
static int load_table(rc_instance *inst, int t) {
    rc_glue *g = (rc_glue *)inst->glue;
    rc_vartable *tab = t == T_REAL ? &inst->rt : t == T_INT ? &inst->it : t == T_BOOL ? &inst->bt : &inst->st;
    char key[64];
    size_t n, k;
    snprintf(key, sizeof key, "vars.%s.vr", TYPE_KEY[t]);
    if ((tab->vr = rc_i64(inst, key, 0, &n)) == NULL) return -1;
    tab->n = n;
    snprintf(key, sizeof key, "vars.%s.causality", TYPE_KEY[t]);
    if ((tab->causality = rc_i64(inst, key, n ? n : 0, NULL)) == NULL && n) return -1;
    snprintf(key, sizeof key, "vars.%s.variability", TYPE_KEY[t]);
    if ((tab->variability = rc_i64(inst, key, n ? n : 0, NULL)) == NULL && n) return -1;
    snprintf(key, sizeof key, "vars.%s.names", TYPE_KEY[t]);
    if ((tab->names = g->names[t] = split_list(inst, key, n)) == NULL) return -1;
    for (k = 0; k < n; k++) {
        if (tab->vr[k] < 0 || tab->vr[k] > 10000000 || tab->causality[k] < 0 || tab->causality[k] > 5 ||
            tab->variability[k] < 0 || tab->variability[k] > 4) {
            rc_log(inst, fmi2Error, "resources/model.rcn: bad %s variable table entry %zu", TYPE_NAME[t], k);
            return -1;
        }
        if ((size_t)tab->vr[k] + 1 > g->n_vr) g->n_vr = (size_t)tab->vr[k] + 1;
    }
    snprintf(key, sizeof key, "vars.%s.start", TYPE_KEY[t]);
    if (t == T_REAL) {
        const double *s = n ? rc_f64(inst, key, n, NULL) : NULL;
        if (n && s == NULL) return -1;
        g->r_start = (double *)calloc(n ? n : 1, sizeof(double));
        inst->r = (double *)calloc(n ? n : 1, sizeof(double));
        if (g->r_start == NULL || inst->r == NULL) return -1;
        if (n) memcpy(g->r_start, s, n * sizeof(double));
    } else if (t == T_INT || t == T_BOOL) {
        const int64_t *s = n ? rc_i64(inst, key, n, NULL) : NULL;
        int *start = (int *)calloc(n ? n : 1, sizeof(int));
        int *val = (int *)calloc(n ? n : 1, sizeof(int));
        if ((n && s == NULL) || start == NULL || val == NULL) {
            free(start);
            free(val);
            return -1;
        }
        for (k = 0; k < n; k++) start[k] = t == T_BOOL ? (s[k] != 0) : (int)s[k];
        if (t == T_INT) {
            g->i_start = start;
            inst->i = val;
        } else {
            g->b_start = start;
            inst->b = val;
        }
    } else {
        if ((g->s_start = split_list(inst, key, n)) == NULL) return -1;
        inst->s = (char **)calloc(n ? n : 1, sizeof(char *));
        if (inst->s == NULL) return -1;
    }
    return 0;
}

static int build_vr_maps(rc_instance *inst) {
    rc_glue *g = (rc_glue *)inst->glue;
    const rc_vartable *tabs[4] = {&inst->rt, &inst->it, &inst->bt, &inst->st};
    int t;
    size_t k;
    for (t = 0; t < 4; t++) {
        g->vr_index[t] = (long *)malloc((g->n_vr ? g->n_vr : 1) * sizeof(long));
        if (g->vr_index[t] == NULL) return -1;
        for (k = 0; k < g->n_vr; k++) g->vr_index[t][k] = -1;
        for (k = 0; k < tabs[t]->n; k++) {
            if (g->vr_index[t][tabs[t]->vr[k]] != -1) {
                rc_log(inst, fmi2Error, "resources/model.rcn: duplicate %s value reference %lld", TYPE_NAME[t],
                       (long long)tabs[t]->vr[k]);
                return -1;
            }
            g->vr_index[t][tabs[t]->vr[k]] = (long)k;
        }
    }
    return 0;
}

/* Copy the start values into the values (instantiate and reset). */
static int apply_start(rc_instance *inst) {
    rc_glue *g = (rc_glue *)inst->glue;
    size_t k;
    if (inst->rt.n) memcpy(inst->r, g->r_start, inst->rt.n * sizeof(double));
    if (inst->it.n) memcpy(inst->i, g->i_start, inst->it.n * sizeof(int));
    if (inst->bt.n) memcpy(inst->b, g->b_start, inst->bt.n * sizeof(int));
    for (k = 0; k < inst->st.n; k++) {
        size_t len = strlen(g->s_start[k]);
        char *copy = (char *)malloc(len + 1);
        if (copy == NULL) return -1;
        memcpy(copy, g->s_start[k], len + 1);
        free(inst->s[k]);
        inst->s[k] = copy;
    }
    inst->dirty = 1;
    return 0;
}

static long find_index(rc_instance *inst, int t, const char *name, int required) {
    const rc_vartable *tabs[4] = {&inst->rt, &inst->it, &inst->bt, &inst->st};
    size_t k;
    for (k = 0; k < tabs[t]->n; k++)
        if (strcmp(tabs[t]->names[k], name) == 0) return (long)k;
    if (required) rc_log(inst, fmi2Error, "no %s variable '%s' in this FMU's variable table", TYPE_NAME[t], name);
    return -1;
}

long rc_real_index(rc_instance *inst, const char *name, int required) { return find_index(inst, T_REAL, name, required); }
long rc_int_index(rc_instance *inst, const char *name, int required) { return find_index(inst, T_INT, name, required); }
long rc_bool_index(rc_instance *inst, const char *name, int required) { return find_index(inst, T_BOOL, name, required); }
long rc_string_index(rc_instance *inst, const char *name, int required) { return find_index(inst, T_STRING, name, required); }

static void free_instance(rc_instance *inst) {
    rc_glue *g;
    size_t k;
    int t;
    if (inst == NULL) return;
    g = (rc_glue *)inst->glue;
    if (inst->model) model_free(inst);
    if (inst->s) {
        for (k = 0; k < inst->st.n; k++) free(inst->s[k]);
        free(inst->s);
    }
    free(inst->r);
    free(inst->i);
    free(inst->b);
    if (inst->arrays) {
        for (k = 0; k < inst->n_arrays; k++) {
            free((void *)inst->arrays[k].name);
        }
        free(inst->arrays);
    }
    if (g) {
        for (t = 0; t < 4; t++) {
            free((void *)g->names[t]);
            free(g->vr_index[t]);
        }
        free(g->s_start);
        free(g->r_start);
        free(g->i_start);
        free(g->b_start);
        free(g->file);
        free(g);
    }
    free((void *)inst->instance_name);
    free(inst);
}

/* ------------------------------------------------------------------ state machine helpers */

static int allowed(rc_instance *inst, const char *fn, int states) {
    if (inst == NULL) return 0;
    if (!(inst->state & states)) {
        rc_log(inst, fmi2Error, "%s is not allowed in the current state (%d)", fn, inst->state);
        return 0;
    }
    return 1;
}

#define ANY_STATE (RC_INSTANTIATED | RC_INIT | RC_STEP | RC_TERMINATED | RC_ERROR)

/* ------------------------------------------------------------------ FMI functions */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t n, const fmi2String categories[]) {
    rc_instance *inst = (rc_instance *)c;
    (void)n;
    (void)categories;
    if (!allowed(inst, "fmi2SetDebugLogging", ANY_STATE)) return fmi2Error;
    inst->logging_on = loggingOn != 0;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    rc_instance *inst;
    rc_glue *g;
    size_t size = 0;
    const char *guid;
    int t;
    (void)visible;
    if (functions == NULL || functions->logger == NULL) return NULL;
    inst = (rc_instance *)calloc(1, sizeof(rc_instance));
    g = (rc_glue *)calloc(1, sizeof(rc_glue));
    if (inst == NULL || g == NULL) {
        free(inst);
        free(g);
        return NULL;
    }
    inst->glue = g;
    inst->cb = functions;
    inst->logging_on = loggingOn != 0;
    {
        const char *nm = instanceName ? instanceName : "";
        char *copy = (char *)malloc(strlen(nm) + 1);
        if (copy == NULL) goto fail;
        strcpy(copy, nm);
        inst->instance_name = copy;
    }
    if (fmuType != fmi2CoSimulation) {
        rc_log(inst, fmi2Error, "this FMU supports co-simulation only");
        goto fail;
    }
    if (load_file(inst, fmuResourceLocation, &g->file, &size) != 0) goto fail;
    if (parse_file(inst, g->file, size) != 0) goto fail;
    guid = NULL;
    {
        const rc_array *a = find_array(inst, "guid");
        if (a && a->dtype == RC_UTF8) guid = (const char *)a->data;
    }
    if (guid == NULL) {
        rc_log(inst, fmi2Error, "resource array 'guid' is missing from resources/model.rcn");
        goto fail;
    }
    if (fmuGUID == NULL || strcmp(guid, fmuGUID) != 0) {
        rc_log(inst, fmi2Error, "GUID mismatch: modelDescription.xml has %s, resources/model.rcn %s",
               fmuGUID ? fmuGUID : "(none)", guid);
        goto fail;
    }
    for (t = 0; t < 4; t++)
        if (load_table(inst, t) != 0) goto fail;
    if (build_vr_maps(inst) != 0 || apply_start(inst) != 0) goto fail;
    inst->state = RC_INSTANTIATED;
    inst->stop_time = HUGE_VAL;
    if (model_instantiate(inst) != fmi2OK) goto fail;
    return inst;
fail:
    free_instance(inst);
    return NULL;
}

void fmi2FreeInstance(fmi2Component c) { free_instance((rc_instance *)c); }

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    rc_instance *inst = (rc_instance *)c;
    (void)toleranceDefined;
    (void)tolerance;
    if (!allowed(inst, "fmi2SetupExperiment", RC_INSTANTIATED)) return fmi2Error;
    if (!isfinite(startTime)) {
        rc_log(inst, fmi2Error, "fmi2SetupExperiment: start time %g is not finite", startTime);
        return fmi2Error;
    }
    inst->start_time = inst->time = startTime;
    inst->stop_time = stopTimeDefined ? stopTime : HUGE_VAL;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    rc_instance *inst = (rc_instance *)c;
    fmi2Status s;
    if (!allowed(inst, "fmi2EnterInitializationMode", RC_INSTANTIATED)) return fmi2Error;
    inst->state = RC_INIT;
    s = model_enter_initialization(inst);
    if (s >= fmi2Error) inst->state = RC_ERROR;
    return s;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    rc_instance *inst = (rc_instance *)c;
    fmi2Status s;
    if (!allowed(inst, "fmi2ExitInitializationMode", RC_INIT)) return fmi2Error;
    s = model_exit_initialization(inst);
    inst->state = s >= fmi2Error ? RC_ERROR : RC_STEP;
    inst->dirty = 1;
    return s;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    rc_instance *inst = (rc_instance *)c;
    if (!allowed(inst, "fmi2Terminate", RC_STEP | RC_ERROR)) return fmi2Error;
    inst->state = RC_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    rc_instance *inst = (rc_instance *)c;
    if (!allowed(inst, "fmi2Reset", ANY_STATE)) return fmi2Error;
    if (apply_start(inst) != 0) return fmi2Error;
    inst->state = RC_INSTANTIATED;
    inst->time = inst->start_time = 0.0;
    inst->stop_time = HUGE_VAL;
    return model_reset(inst);
}

/* --- get/set --- */

static long lookup(rc_instance *inst, int t, fmi2ValueReference vr, const char *fn) {
    rc_glue *g = (rc_glue *)inst->glue;
    long k = vr < g->n_vr ? g->vr_index[t][vr] : -1;
    if (k < 0) rc_log(inst, fmi2Error, "%s: no %s variable with value reference %u", fn, TYPE_NAME[t], vr);
    return k;
}

static fmi2Status refresh(rc_instance *inst) {
    if (inst->dirty && (inst->state & (RC_INIT | RC_STEP | RC_TERMINATED))) {
        fmi2Status s = model_outputs(inst);
        if (s >= fmi2Error) return s;
        inst->dirty = 0;
    }
    return fmi2OK;
}

/* May variable k of table tab be set now? */
static int settable(rc_instance *inst, const rc_vartable *tab, long k, const char *fn) {
    int64_t c = tab->causality[k], v = tab->variability[k];
    int ok;
    if (c == RC_INPUT) ok = (inst->state & (RC_INSTANTIATED | RC_INIT | RC_STEP)) != 0;
    else if (c == RC_PARAMETER && v == RC_TUNABLE) ok = (inst->state & (RC_INSTANTIATED | RC_INIT | RC_STEP)) != 0;
    else if (c == RC_PARAMETER && v == RC_FIXED) ok = (inst->state & (RC_INSTANTIATED | RC_INIT)) != 0;
    else ok = 0;
    if (!ok) rc_log(inst, fmi2Error, "%s: variable '%s' cannot be set in this state (causality %d, variability %d)",
                    fn, tab->names[k], (int)c, (int)v);
    return ok;
}

#define GET_STATES (RC_INIT | RC_STEP | RC_TERMINATED | RC_ERROR)
#define SET_STATES (RC_INSTANTIATED | RC_INIT | RC_STEP)

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    rc_instance *inst = (rc_instance *)c;
    size_t j;
    if (!allowed(inst, "fmi2GetReal", GET_STATES)) return fmi2Error;
    if (nvr && (vr == NULL || value == NULL)) return fmi2Error;
    if (refresh(inst) >= fmi2Error) return fmi2Error;
    for (j = 0; j < nvr; j++) {
        long k = lookup(inst, T_REAL, vr[j], "fmi2GetReal");
        if (k < 0) return fmi2Error;
        value[j] = inst->r[k];
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    rc_instance *inst = (rc_instance *)c;
    size_t j;
    if (!allowed(inst, "fmi2GetInteger", GET_STATES)) return fmi2Error;
    if (nvr && (vr == NULL || value == NULL)) return fmi2Error;
    if (refresh(inst) >= fmi2Error) return fmi2Error;
    for (j = 0; j < nvr; j++) {
        long k = lookup(inst, T_INT, vr[j], "fmi2GetInteger");
        if (k < 0) return fmi2Error;
        value[j] = inst->i[k];
    }
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    rc_instance *inst = (rc_instance *)c;
    size_t j;
    if (!allowed(inst, "fmi2GetBoolean", GET_STATES)) return fmi2Error;
    if (nvr && (vr == NULL || value == NULL)) return fmi2Error;
    if (refresh(inst) >= fmi2Error) return fmi2Error;
    for (j = 0; j < nvr; j++) {
        long k = lookup(inst, T_BOOL, vr[j], "fmi2GetBoolean");
        if (k < 0) return fmi2Error;
        value[j] = inst->b[k] ? fmi2True : fmi2False;
    }
    return fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    rc_instance *inst = (rc_instance *)c;
    size_t j;
    if (!allowed(inst, "fmi2GetString", GET_STATES)) return fmi2Error;
    if (nvr && (vr == NULL || value == NULL)) return fmi2Error;
    for (j = 0; j < nvr; j++) {
        long k = lookup(inst, T_STRING, vr[j], "fmi2GetString");
        if (k < 0) return fmi2Error;
        value[j] = inst->s[k];
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    rc_instance *inst = (rc_instance *)c;
    size_t j;
    if (!allowed(inst, "fmi2SetReal", SET_STATES)) return fmi2Error;
    if (nvr && (vr == NULL || value == NULL)) return fmi2Error;
    for (j = 0; j < nvr; j++) {
        long k = lookup(inst, T_REAL, vr[j], "fmi2SetReal");
        if (k < 0 || !settable(inst, &inst->rt, k, "fmi2SetReal")) return fmi2Error;
        inst->r[k] = value[j];
    }
    if (nvr) inst->dirty = 1;
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    rc_instance *inst = (rc_instance *)c;
    size_t j;
    if (!allowed(inst, "fmi2SetInteger", SET_STATES)) return fmi2Error;
    if (nvr && (vr == NULL || value == NULL)) return fmi2Error;
    for (j = 0; j < nvr; j++) {
        long k = lookup(inst, T_INT, vr[j], "fmi2SetInteger");
        if (k < 0 || !settable(inst, &inst->it, k, "fmi2SetInteger")) return fmi2Error;
        inst->i[k] = value[j];
    }
    if (nvr) inst->dirty = 1;
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    rc_instance *inst = (rc_instance *)c;
    size_t j;
    if (!allowed(inst, "fmi2SetBoolean", SET_STATES)) return fmi2Error;
    if (nvr && (vr == NULL || value == NULL)) return fmi2Error;
    for (j = 0; j < nvr; j++) {
        long k = lookup(inst, T_BOOL, vr[j], "fmi2SetBoolean");
        if (k < 0 || !settable(inst, &inst->bt, k, "fmi2SetBoolean")) return fmi2Error;
        inst->b[k] = value[j] != fmi2False;
    }
    if (nvr) inst->dirty = 1;
    return fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    rc_instance *inst = (rc_instance *)c;
    size_t j;
    if (!allowed(inst, "fmi2SetString", SET_STATES)) return fmi2Error;
    if (nvr && (vr == NULL || value == NULL)) return fmi2Error;
    for (j = 0; j < nvr; j++) {
        long k = lookup(inst, T_STRING, vr[j], "fmi2SetString");
        char *copy;
        const char *v = value[j] ? value[j] : "";
        if (k < 0 || !settable(inst, &inst->st, k, "fmi2SetString")) return fmi2Error;
        copy = (char *)malloc(strlen(v) + 1);
        if (copy == NULL) return fmi2Error;
        strcpy(copy, v);
        free(inst->s[k]);
        inst->s[k] = copy;
    }
    if (nvr) inst->dirty = 1;
    return fmi2OK;
}

/* --- FMU state, derivatives: not supported (canGetAndSetFMUstate = false) --- */

static fmi2Status unsupported(fmi2Component c, const char *fn) {
    rc_log((rc_instance *)c, fmi2Error, "%s is not supported by this FMU", fn);
    return fmi2Error;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)s; return unsupported(c, "fmi2GetFMUstate"); }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { (void)s; return unsupported(c, "fmi2SetFMUstate"); }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)s; return unsupported(c, "fmi2FreeFMUstate"); }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) {
    (void)s; (void)n;
    return unsupported(c, "fmi2SerializedFMUstateSize");
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) {
    (void)s; (void)b; (void)n;
    return unsupported(c, "fmi2SerializeFMUstate");
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s) {
    (void)s; (void)b; (void)n;
    return unsupported(c, "fmi2DeSerializeFMUstate");
}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz, const fmi2Real dv[],
                                        fmi2Real dz[]) {
    (void)u; (void)nu; (void)z; (void)nz; (void)dv; (void)dz;
    return unsupported(c, "fmi2GetDirectionalDerivative");
}
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr; (void)nvr; (void)order; (void)value;
    return unsupported(c, "fmi2SetRealInputDerivatives");
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    (void)vr; (void)nvr; (void)order; (void)value;
    return unsupported(c, "fmi2GetRealOutputDerivatives");
}
fmi2Status fmi2CancelStep(fmi2Component c) { return unsupported(c, "fmi2CancelStep"); }

/* --- stepping --- */

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    rc_instance *inst = (rc_instance *)c;
    fmi2Status s;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!allowed(inst, "fmi2DoStep", RC_STEP)) return fmi2Error;
    if (!(h > 0.0) || !isfinite(h) || !isfinite(t)) {
        rc_log(inst, fmi2Error, "fmi2DoStep at t = %g: step size %g must be finite and > 0", t, h);
        return fmi2Error;
    }
    s = model_do_step(inst, t, h);
    if (s >= fmi2Error) {
        inst->state = RC_ERROR;
        return s;
    }
    inst->time = t + h;
    inst->dirty = 1;
    return s;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    (void)s; (void)value;
    return unsupported(c, "fmi2GetStatus");
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    rc_instance *inst = (rc_instance *)c;
    if (inst == NULL || value == NULL) return fmi2Error;
    if (s == fmi2LastSuccessfulTime) {
        *value = inst->time;
        return fmi2OK;
    }
    return unsupported(c, "fmi2GetRealStatus (other than fmi2LastSuccessfulTime)");
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)s; (void)value;
    return unsupported(c, "fmi2GetIntegerStatus");
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    (void)s; (void)value;
    return unsupported(c, "fmi2GetBooleanStatus");
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)s; (void)value;
    return unsupported(c, "fmi2GetStringStatus");
}
