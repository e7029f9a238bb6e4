/* callback.c — see callback.h. */
#include "server/callback.h"

#include <curl/curl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

static size_t discard(char *p, size_t sz, size_t n, void *ud)
{
    (void)p;
    (void)ud;
    return sz * n;
}

static long post_once(const char *url, const char *body)
{
    CURL *c = curl_easy_init();
    if (!c) return -1;
    struct curl_slist *h = curl_slist_append(NULL, "Content-Type: application/json");
    curl_easy_setopt(c, CURLOPT_URL, url);
    curl_easy_setopt(c, CURLOPT_POSTFIELDS, body);
    curl_easy_setopt(c, CURLOPT_HTTPHEADER, h);
    curl_easy_setopt(c, CURLOPT_CONNECTTIMEOUT, 5L);
    curl_easy_setopt(c, CURLOPT_TIMEOUT, CALLBACK_TIMEOUT_S);
    curl_easy_setopt(c, CURLOPT_NOSIGNAL, 1L);
    curl_easy_setopt(c, CURLOPT_FOLLOWLOCATION, 0L); /* a redirect could leave the allow-list */
    curl_easy_setopt(c, CURLOPT_PROTOCOLS_STR, "http,https");
    curl_easy_setopt(c, CURLOPT_WRITEFUNCTION, discard);
    long status = -1;
    if (curl_easy_perform(c) == CURLE_OK) curl_easy_getinfo(c, CURLINFO_RESPONSE_CODE, &status);
    curl_slist_free_all(h);
    curl_easy_cleanup(c);
    return status;
}

long callback_deliver(api_ctx *api, db_conn *c, int64_t id, volatile int *stop)
{
    db_job_row j = {0};
    if (db_job_get(c, id, &j) != DB_OK) return 0;
    json_t *rq = j.request_json ? json_loads(j.request_json, 0, NULL) : NULL;
    const char *url = json_string_value(json_object_get(rq, "callback_url"));
    long status = 0;
    if (url && !api_host_allowed(url, api->callback_hosts)) {
        fprintf(stderr, "frame-server: job %lld: callback host not allowed: %s\n", (long long)id, url);
        status = -1;
    } else if (url) {
        json_t *o = api_job_json(&j);
        char *body = json_dumps(o, JSON_COMPACT);
        json_decref(o);
        double wait_s = 0.5;
        for (int t = 0; t < CALLBACK_TRIES && body; t++) {
            status = post_once(url, body);
            if (status >= 200 && status < 300) break;
            if (status >= 400 && status < 500 && status != 408 && status != 429) break; /* the receiver refuses */
            for (double w = 0; w < wait_s && !(stop && *stop); w += 0.1) {
                struct timespec ts = {0, 100000000};
                nanosleep(&ts, NULL);
            }
            wait_s *= 2;
        }
        if (status < 200 || status >= 300)
            fprintf(stderr, "frame-server: job %lld: callback %s failed (last status %ld)\n", (long long)id, url, status);
        free(body);
    }
    json_decref(rq);
    db_job_clear(&j);
    return status;
}
