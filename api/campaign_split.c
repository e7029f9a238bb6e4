/* campaign_split.c — a campaign's request split into its children's
 * requests, and the check of its "campaign" member (api/campaign.h). Apart
 * from api/campaign.c, which ends a parent with the kinds' own assembly
 * (api/footprint.c): the submit (api/identify.c) links only this. */
#include "api/campaign.h"
#include "api/handlers.h"

#include <stdlib.h>
#include <string.h>

int api_campaign_check(const json_t *body, api_response *res)
{
    const json_t *cp = json_object_get(body, "campaign");
    if (!cp || json_is_boolean(cp)) return 0;
    if (!json_is_object(cp))
        return api_problem(res, API_P_VALIDATION, "campaign", "campaign must be true, false or {\"group\": n}");
    const char *k;
    json_t *v;
    json_object_foreach((json_t *)cp, k, v) if (strcmp(k, "group")) return api_problem(
        res, API_P_VALIDATION, "campaign", "campaign has no member \"%s\" (only \"group\")", k);
    const json_t *g = json_object_get(cp, "group");
    if (g && (!json_is_integer(g) || json_integer_value(g) < 1 || json_integer_value(g) > 1000))
        return api_problem(res, API_P_VALIDATION, "campaign.group",
                           "campaign.group must be an integer from 1 to 1000 (conditions per child job)");
    return 0;
}

void api_campaign_children_free(char **kids, int n)
{
    for (int i = 0; kids && i < n; i++) free(kids[i]);
    free(kids);
}

/* The children's requests: body without "campaign" and "callback_url" (a child's callback would reach the
 * client once per child: the parent is the job it asked for), with "campaign_child" set to member(k). */
static char **split(const json_t *body, int nk, json_t *(*member)(int k, const void *ud), const void *ud, int *n,
                    int *oom)
{
    char **kids = calloc((size_t)nk, sizeof *kids);
    json_t *base = json_deep_copy(body);
    if (!kids || !base) {
        free(kids);
        json_decref(base);
        return *oom = 1, NULL;
    }
    json_object_del(base, "campaign");
    json_object_del(base, "callback_url");
    for (int k = 0; k < nk && !*oom; k++) {
        json_t *m = member(k, ud);
        *oom |= !m || json_object_set_new(base, "campaign_child", m);
        kids[k] = *oom ? NULL : json_dumps(base, JSON_COMPACT | JSON_SORT_KEYS | JSON_REAL_PRECISION(17));
        *oom |= !kids[k];
    }
    json_decref(base);
    if (*oom) {
        api_campaign_children_free(kids, nk);
        return NULL;
    }
    *n = nk;
    return kids;
}

typedef struct {
    json_int_t group, ncond;
} cond_split;

/* an identification's child: its group of conditions */
static json_t *conditions_member(int k, const void *ud)
{
    const cond_split *s = ud;
    json_t *idx = json_array();
    for (json_int_t i = k * s->group; idx && i < (k + 1) * s->group && i < s->ncond; i++)
        json_array_append_new(idx, json_integer(i));
    return idx ? json_pack("{s:o}", "conditions", idx) : NULL;
}

/* a footprint's child: one trajectory (0 the main one, k the alternative k) */
static json_t *trajectory_member(int k, const void *ud)
{
    (void)ud;
    return json_pack("{s:i}", "trajectory", k);
}

char **api_campaign_children(db_conn *c, const char *kind, const json_t *body, int *n, int *oom)
{
    *n = 0;
    *oom = 0;
    const json_t *cp = json_object_get(body, "campaign");
    if (!cp || json_is_false(cp) || !kind) return NULL;
    if (!strcmp(kind, "footprint")) { /* the main trajectory and each alternative */
        int nk = 1 + (int)json_array_size(json_object_get(body, "alternatives"));
        return json_is_true(cp) && nk > 1 ? split(body, nk, trajectory_member, NULL, n, oom) : NULL;
    }
    if (strcmp(kind, "identify")) return NULL;
    const char *mode = json_string_value(json_object_get(body, "mode"));
    if (mode && strcmp(mode, "per_condition")) return NULL; /* shared: one set, nothing to split */
    cond_split s = {json_object_get(cp, "group") ? json_integer_value(json_object_get(cp, "group")) : 1, 0};
    char *doc = NULL;
    if (db_dataset_get(c, json_integer_value(json_object_get(body, "dataset_id")), &doc) != DB_OK) return NULL;
    json_t *ds = json_loads(doc, 0, NULL);
    free(doc);
    s.ncond = (json_int_t)json_array_size(json_object_get(ds, "conditions"));
    json_decref(ds);
    if (s.group < 1 || s.ncond <= s.group) return NULL; /* one child would be the whole job */
    int nk = (int)((s.ncond + s.group - 1) / s.group);
    if (nk > API_CAMPAIGN_MAX_CHILDREN) return NULL;
    return split(body, nk, conditions_member, &s, n, oom);
}
