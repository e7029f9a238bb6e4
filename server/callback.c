/* callback.c — see callback.h. */
#include "server/callback.h"
#include "api/jobs.h"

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

long callback_deliver(api_ctx *api, int64_t id, atomic_int *stop)
{
    api_job_view j;
    if (api_job_view_get(api, id, &j)) return 0;
    const char *url = j.callback_url;
    long status = 0;
    if (url && !api_host_allowed(url, api->callback_hosts)) {
        fprintf(stderr, "frame-server: job %lld: callback host not allowed: %s\n", (long long)id, url);
        status = -1;
    } else if (url) {
        char *body = json_dumps(j.json, JSON_COMPACT);
        double wait_s = 0.5;
        for (int t = 0; t < CALLBACK_TRIES && body; t++) {
            status = post_once(url, body);
            if (status >= 200 && status < 300) break;
            if (status >= 300 && status < 400) { /* final: redirects are not followed (the allow-list), nor retried */
                fprintf(stderr, "frame-server: job %lld: callback %s answered %ld (a redirect): not followed\n",
                        (long long)id, url, status);
                break;
            }
            if (status >= 400 && status < 500 && status != 408 && status != 429) break; /* the receiver refuses */
            for (double w = 0; w < wait_s && !(stop && atomic_load(stop)); w += 0.1) {
                struct timespec ts = {0, 100000000};
                nanosleep(&ts, NULL);
            }
            wait_s *= 2;
        }
        if (status < 200 || status >= 400)
            fprintf(stderr, "frame-server: job %lld: callback %s failed (last status %ld)\n", (long long)id, url,
                    status);
        free(body);
    }
    api_job_view_clear(&j);
    return status;
}
