"""``/api/rules``: stored optimised rule sets (``auv-rules/1``), made by optimisation jobs or uploaded."""

from __future__ import annotations

from fastapi import APIRouter, Response

from missions.rules_file import RuleSetFile, load_rules
from server.api.dependencies import StudioDep
from server.api.errors import ApiError, error_responses
from server.api.models import Id, RuleSetPage, RuleSetRename, RuleSetSummary
from server.api.routes.paging import Cursor, Limit, list_page

router = APIRouter(prefix="/api/rules", tags=["rules"])


@router.post(
    "",
    status_code=201,
    response_model=RuleSetSummary,
    responses=error_responses(401, 409, 413, 422),
    summary="Store an auv-rules/1 rule set",
)
async def create_rules(document: RuleSetFile, studio: StudioDep, response: Response) -> RuleSetSummary:
    data = document.model_dump(mode="json")
    load_rules(data)  # the rule base itself must be usable (widths, shapes)
    if studio.store.count("rules") >= studio.settings.max_rules:
        raise ApiError(
            409, f"the store holds its limit of {studio.settings.max_rules} rule sets; delete some"
        )
    row = studio.store.insert_rules(data)
    response.headers["Location"] = f"/api/rules/{row['id']}"
    return RuleSetSummary(**{k: row[k] for k in RuleSetSummary.model_fields})


@router.get("", response_model=RuleSetPage, responses=error_responses(422), summary="List stored rule sets")
async def list_rules(studio: StudioDep, limit: Limit = 50, cursor: Cursor = None) -> RuleSetPage:
    page = list_page(lambda: studio.store.rule_sets(limit, cursor))
    return RuleSetPage(items=[RuleSetSummary(**item) for item in page.items], next_cursor=page.next_cursor)


@router.get(
    "/{rules_id}",
    response_model=RuleSetFile,
    responses=error_responses(404, 422),
    summary="One rule set (auv-rules/1, with its provenance)",
)
async def read_rules(rules_id: Id, studio: StudioDep) -> Response:
    row = studio.store.rule_set(rules_id)
    if row is None:
        raise ApiError(404, f"no rule set {rules_id}")
    return Response(row["document"], media_type="application/json")


@router.patch(
    "/{rules_id}",
    response_model=RuleSetSummary,
    responses=error_responses(401, 404, 413, 422),
    summary="Rename a stored rule set (its list entry and its document)",
)
async def rename_rules(rules_id: Id, body: RuleSetRename, studio: StudioDep) -> RuleSetSummary:
    row = studio.store.rename_rules(rules_id, body.name)
    if row is None:
        raise ApiError(404, f"no rule set {rules_id}")
    return RuleSetSummary(**{k: row[k] for k in RuleSetSummary.model_fields})


@router.delete(
    "/{rules_id}",
    status_code=204,
    responses=error_responses(401, 404, 422),
    summary="Delete a stored rule set (runs keep their own copy)",
)
async def delete_rules(rules_id: Id, studio: StudioDep) -> Response:
    if not studio.store.delete_rules(rules_id):
        raise ApiError(404, f"no rule set {rules_id}")
    return Response(status_code=204)
