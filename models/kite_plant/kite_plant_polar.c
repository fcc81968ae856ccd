/*
 * kite_plant_polar.c -- polar CSV loading and Hermite interpolation
 * (see kite_plant_polar.h and readme.md, section "Polar").
 */
#define _POSIX_C_SOURCE 200809L /* stat() */
#include "kite_plant_polar.h"

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#ifndef S_ISREG
#define S_ISREG(m) (((m) & S_IFMT) == S_IFREG)
#endif

#define KP_DEG (KP_PI / 180.0)
#define KP_LINE_MAX 4096
#define KP_HEADER "alpha_deg,cl,cd"

void kp_hermite_slopes(size_t n, const double *x, const double *y, double *m) {
    /* h_i = x_{i+1} - x_i, d_i = (y_{i+1} - y_i) / h_i */
    for (size_t i = 1; i + 1 < n; i++) {
        const double h0 = x[i] - x[i - 1], h1 = x[i + 1] - x[i];
        const double d0 = (y[i] - y[i - 1]) / h0, d1 = (y[i + 1] - y[i]) / h1;
        m[i] = (h1 * d0 + h0 * d1) / (h0 + h1);
    }
    {
        const double h0 = x[1] - x[0], h1 = x[2] - x[1];
        const double d0 = (y[1] - y[0]) / h0, d1 = (y[2] - y[1]) / h1;
        m[0] = ((2.0 * h0 + h1) * d0 - h0 * d1) / (h0 + h1);
    }
    {
        const double ha = x[n - 1] - x[n - 2], hb = x[n - 2] - x[n - 3]; /* h_{n-2}, h_{n-3} */
        const double da = (y[n - 1] - y[n - 2]) / ha, db = (y[n - 2] - y[n - 3]) / hb;
        m[n - 1] = ((2.0 * ha + hb) * da - ha * db) / (ha + hb);
    }
}

size_t kp_hermite_segment(size_t n, const double *x, double a) {
    size_t lo = 0, hi = n - 1; /* invariant: x[lo] <= a, and a < x[hi] or hi == n-1 */
    while (hi - lo > 1) {
        const size_t mid = lo + (hi - lo) / 2;
        if (a >= x[mid]) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    return lo;
}

void kp_hermite_eval(size_t n, const double *x, const double *y, const double *m, double a,
                     double *value, double *deriv) {
    const size_t i = kp_hermite_segment(n, x, a);
    const double h = x[i + 1] - x[i];
    const double t = (a - x[i]) / h;
    const double t2 = t * t, t3 = t2 * t;
    *value = (2.0 * t3 - 3.0 * t2 + 1.0) * y[i] + (t3 - 2.0 * t2 + t) * h * m[i] +
             (-2.0 * t3 + 3.0 * t2) * y[i + 1] + (t3 - t2) * h * m[i + 1];
    if (deriv != NULL) {
        *deriv = ((6.0 * t2 - 6.0 * t) * y[i] + (3.0 * t2 - 4.0 * t + 1.0) * h * m[i] +
                  (-6.0 * t2 + 6.0 * t) * y[i + 1] + (3.0 * t2 - 2.0 * t) * h * m[i + 1]) /
                 h;
    }
}

void kp_polar_free(KpPolar *polar) {
    if (polar == NULL) {
        return;
    }
    free(polar->alpha);
    free(polar->cl);
    free(polar->cd);
    free(polar->m_cl);
    free(polar->m_cd);
    free(polar);
}

int kp_polar_from_rows(size_t n, const double *alpha_deg, const double *cl, const double *cd,
                       const char *source, KpPolar **out, KcError *err) {
    *out = NULL;
    if (n < KP_POLAR_MIN_ROWS) {
        return kc_fail(err, "polar_file '%s': %zu data rows, at least %d required", source, n,
                       KP_POLAR_MIN_ROWS);
    }
    for (size_t i = 0; i < n; i++) {
        if (!isfinite(alpha_deg[i]) || !isfinite(cl[i]) || !isfinite(cd[i])) {
            return kc_fail(err, "polar_file '%s': row %zu has a non-finite value (%g, %g, %g)",
                           source, i + 1, alpha_deg[i], cl[i], cd[i]);
        }
        if (i > 0 && !(alpha_deg[i] > alpha_deg[i - 1])) {
            return kc_fail(err,
                           "polar_file '%s': alpha_deg not strictly increasing at row %zu "
                           "(%.17g after %.17g)",
                           source, i + 1, alpha_deg[i], alpha_deg[i - 1]);
        }
    }
    KpPolar *p = calloc(1, sizeof *p);
    if (p == NULL) {
        return kc_fail(err, "polar_file '%s': out of memory", source);
    }
    p->n = n;
    p->alpha = malloc(n * sizeof(double));
    p->cl = malloc(n * sizeof(double));
    p->cd = malloc(n * sizeof(double));
    p->m_cl = malloc(n * sizeof(double));
    p->m_cd = malloc(n * sizeof(double));
    if (!p->alpha || !p->cl || !p->cd || !p->m_cl || !p->m_cd) {
        kp_polar_free(p);
        return kc_fail(err, "polar_file '%s': out of memory", source);
    }
    for (size_t i = 0; i < n; i++) {
        p->alpha[i] = alpha_deg[i] * KP_DEG;
        p->cl[i] = cl[i];
        p->cd[i] = cd[i];
    }
    for (size_t i = 1; i < n; i++) {
        if (!(p->alpha[i] > p->alpha[i - 1])) { /* distinct degrees, equal radians */
            kp_polar_free(p);
            return kc_fail(err,
                           "polar_file '%s': alpha_deg %.17g and %.17g at rows %zu, %zu coincide "
                           "in radians",
                           source, alpha_deg[i - 1], alpha_deg[i], i, i + 1);
        }
    }
    kp_hermite_slopes(n, p->alpha, p->cl, p->m_cl);
    kp_hermite_slopes(n, p->alpha, p->cd, p->m_cd);
    snprintf(p->source, sizeof p->source, "%s", source);
    *out = p;
    return 0;
}

/* Trims leading/trailing white space in place; returns the start. */
static char *trim(char *s) {
    while (*s != '\0' && isspace((unsigned char)*s)) {
        s++;
    }
    size_t len = strlen(s);
    while (len > 0 && isspace((unsigned char)s[len - 1])) {
        s[--len] = '\0';
    }
    return s;
}

static const char *const kp_column[3] = {"alpha_deg", "cl", "cd"};

/* Parses one data row of exactly three comma-separated finite numbers. */
static int parse_row(char *line, const char *path, long line_no, double v[3], KcError *err) {
    char *field = line;
    for (int k = 0; k < 3; k++) {
        char *comma = strchr(field, ',');
        if (k < 2 && comma == NULL) {
            return kc_fail(err, "polar_file '%s' line %ld: expected 3 comma-separated values, got '%.80s'",
                           path, line_no, line);
        }
        if (k == 2 && comma != NULL) {
            return kc_fail(err, "polar_file '%s' line %ld: more than 3 values in '%.80s'", path,
                           line_no, line);
        }
        if (comma != NULL) {
            *comma = '\0';
        }
        char *tok = trim(field);
        char *end = NULL;
        errno = 0;
        const double x = strtod(tok, &end);
        if (*tok == '\0' || end == tok || *end != '\0') {
            return kc_fail(err, "polar_file '%s' line %ld: malformed number '%.80s' in column %s",
                           path, line_no, tok, kp_column[k]);
        }
        if (!isfinite(x) || errno == ERANGE) {
            return kc_fail(err,
                           "polar_file '%s' line %ld: non-finite or out-of-range value '%.80s' in "
                           "column %s",
                           path, line_no, tok, kp_column[k]);
        }
        v[k] = x;
        field = (comma != NULL) ? comma + 1 : field;
    }
    return 0;
}

static int push_row(double **a, double **b, double **c, size_t *n, size_t *cap, const double v[3]) {
    if (*n == *cap) {
        const size_t cap2 = (*cap == 0) ? 64 : 2 * *cap;
        double *a2 = realloc(*a, cap2 * sizeof(double));
        if (a2 == NULL) {
            return 1;
        }
        *a = a2;
        double *b2 = realloc(*b, cap2 * sizeof(double));
        if (b2 == NULL) {
            return 1;
        }
        *b = b2;
        double *c2 = realloc(*c, cap2 * sizeof(double));
        if (c2 == NULL) {
            return 1;
        }
        *c = c2;
        *cap = cap2;
    }
    (*a)[*n] = v[0];
    (*b)[*n] = v[1];
    (*c)[*n] = v[2];
    (*n)++;
    return 0;
}

/* Size and 64-bit FNV-1a digest of a regular file's bytes; 0 when it cannot be read. */
static int file_digest(const char *path, unsigned long long *size, unsigned long long *digest) {
    struct stat info;
    if (stat(path, &info) != 0 || !S_ISREG(info.st_mode)) {
        return 0;
    }
    FILE *f = fopen(path, "rb");
    if (f == NULL) {
        return 0;
    }
    unsigned char buf[8192];
    unsigned long long hash = 14695981039346656037ULL, total = 0;
    size_t got;
    while ((got = fread(buf, 1, sizeof buf, f)) > 0) {
        for (size_t i = 0; i < got; i++) {
            hash = (hash ^ buf[i]) * 1099511628211ULL;
        }
        total += got;
    }
    const int ok = !ferror(f);
    fclose(f);
    *size = total;
    *digest = hash;
    return ok;
}

int kp_polar_load(const char *path, KpPolar **out, KcError *err) {
    *out = NULL;
    /* only regular files: a FIFO would block fopen and a device such as
     * /dev/zero would be read for ever */
    struct stat info;
    if (stat(path, &info) != 0) {
        return kc_fail(err, "polar_file '%s': cannot open (%s)", path, strerror(errno));
    }
    if (!S_ISREG(info.st_mode)) {
        return kc_fail(err, "polar_file '%s': not a regular file", path);
    }
    /* the bytes as they are before parsing: a change during the parse gives another
     * digest at the next kp_polar_is_file, which then reads the file again */
    unsigned long long size = 0, digest = 0;
    const int digested = file_digest(path, &size, &digest);
    FILE *f = fopen(path, "rb");
    if (f == NULL) {
        return kc_fail(err, "polar_file '%s': cannot open (%s)", path, strerror(errno));
    }
    char buf[KP_LINE_MAX];
    long line_no = 0;
    int header_seen = 0;
    int rc = 0;
    double *a = NULL, *b = NULL, *c = NULL;
    size_t n = 0, cap = 0;
    while (fgets(buf, sizeof buf, f) != NULL) {
        line_no++;
        const size_t len = strlen(buf);
        if (len == sizeof buf - 1 && buf[len - 1] != '\n' && !feof(f)) {
            rc = kc_fail(err, "polar_file '%s' line %ld: longer than %d characters", path, line_no,
                         KP_LINE_MAX - 2);
            break;
        }
        char *line = buf;
        if (line_no == 1 && (unsigned char)line[0] == 0xEF && (unsigned char)line[1] == 0xBB &&
            (unsigned char)line[2] == 0xBF) {
            line += 3; /* UTF-8 byte order mark */
        }
        line = trim(line);
        if (*line == '\0' || *line == '#') {
            continue;
        }
        if (!header_seen) {
            if (strcmp(line, KP_HEADER) != 0) {
                rc = kc_fail(err, "polar_file '%s' line %ld: header must be '%s', found '%.80s'",
                             path, line_no, KP_HEADER, line);
                break;
            }
            header_seen = 1;
            continue;
        }
        double v[3];
        rc = parse_row(line, path, line_no, v, err);
        if (rc != 0) {
            break;
        }
        if (n > 0 && !(v[0] > a[n - 1])) {
            rc = kc_fail(err,
                         "polar_file '%s' line %ld: alpha_deg %.17g not greater than the previous "
                         "%.17g (must be strictly increasing)",
                         path, line_no, v[0], a[n - 1]);
            break;
        }
        if (push_row(&a, &b, &c, &n, &cap, v) != 0) {
            rc = kc_fail(err, "polar_file '%s': out of memory at line %ld", path, line_no);
            break;
        }
    }
    if (rc == 0 && ferror(f)) {
        rc = kc_fail(err, "polar_file '%s': read error after line %ld", path, line_no);
    }
    fclose(f);
    if (rc == 0 && !header_seen) {
        rc = kc_fail(err, "polar_file '%s': no header line '%s' (file has %ld lines)", path,
                     KP_HEADER, line_no);
    }
    if (rc == 0 && n < KP_POLAR_MIN_ROWS) {
        rc = kc_fail(err, "polar_file '%s' line %ld: %zu data rows, at least %d required", path,
                     line_no, n, KP_POLAR_MIN_ROWS);
    }
    if (rc == 0) {
        rc = kp_polar_from_rows(n, a, b, c, path, out, err);
    }
    if (rc == 0 && digested && strlen(path) < sizeof (*out)->path) {
        KpPolar *p = *out;
        p->from_file = 1;
        memcpy(p->path, path, strlen(path) + 1);
        p->file_size = size;
        p->file_digest = digest;
    }
    free(a);
    free(b);
    free(c);
    return rc;
}

int kp_polar_is_file(const KpPolar *polar, const char *path) {
    unsigned long long size, digest;
    if (polar == NULL || !polar->from_file || strcmp(polar->path, path) != 0 ||
        !file_digest(path, &size, &digest)) {
        return 0;
    }
    return polar->file_size == size && polar->file_digest == digest;
}

static int check_range(const KpPolar *p, double alpha, KcError *err) {
    if (!(alpha >= p->alpha[0] && alpha <= p->alpha[p->n - 1])) {
        return kc_fail(err, "alpha = %.6g deg outside the polar range [%.6g, %.6g] deg of polar_file '%s'",
                       alpha / KP_DEG, p->alpha[0] / KP_DEG, p->alpha[p->n - 1] / KP_DEG,
                       p->source);
    }
    return 0;
}

int kp_polar_eval(const KpPolar *polar, double alpha, double *cl, double *cd, KcError *err) {
    if (check_range(polar, alpha, err) != 0) {
        return 1;
    }
    kp_hermite_eval(polar->n, polar->alpha, polar->cl, polar->m_cl, alpha, cl, NULL);
    kp_hermite_eval(polar->n, polar->alpha, polar->cd, polar->m_cd, alpha, cd, NULL);
    return 0;
}

int kp_polar_eval_deriv(const KpPolar *polar, double alpha, double *dcl, double *dcd,
                        KcError *err) {
    double value;
    if (check_range(polar, alpha, err) != 0) {
        return 1;
    }
    kp_hermite_eval(polar->n, polar->alpha, polar->cl, polar->m_cl, alpha, &value, dcl);
    kp_hermite_eval(polar->n, polar->alpha, polar->cd, polar->m_cd, alpha, &value, dcd);
    return 0;
}
