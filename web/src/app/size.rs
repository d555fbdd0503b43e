//! Size: motor-sizing jobs on the server (`/optimize`), their progress, results and history.

use super::{Ctx, Figure};
use crate::browser::{self, EventStream};
use crate::view_model::explain;
use crate::view_model::params::Param;
use crate::view_model::size::{
    heatmap, job_lines, pareto_plot, sizable, summary, JobLine, JobView, Pick, Pickable, SizeForm,
    Snapshot,
};
use leptos::prelude::*;
use sim_core::ArchId;
use std::sync::Arc;
use wasm_bindgen::JsCast;

/// A finished job, drawn.
struct Drawn {
    arch: ArchId,
    heat: Option<Pickable>,
    pareto: Option<Pickable>,
    summary: Vec<(String, String)>,
    optimum: Pick,
    baseline: Option<Pick>,
}

/// Shared state of the section (all `Copy`).
#[derive(Clone, Copy)]
struct SizeState {
    snapshot: RwSignal<Option<Snapshot>>,
    drawn: RwSignal<Option<Arc<Drawn>>>,
    error: RwSignal<Option<String>>,
    jobs: RwSignal<Vec<JobLine>>,
    jobs_error: RwSignal<Option<String>>,
    stream: StoredValue<Option<EventStream>, LocalStorage>,
}

impl SizeState {
    fn refresh_jobs(self) {
        leptos::task::spawn_local(async move {
            match browser::fetch("GET", "/optimize", None).await {
                Ok((200, body)) => match job_lines(&body) {
                    Ok(lines) => {
                        self.jobs.set(lines);
                        self.jobs_error.set(None);
                    }
                    Err(e) => self.jobs_error.set(Some(e)),
                },
                Ok((status, body)) => self
                    .jobs_error
                    .set(Some(browser::error_message(status, &body))),
                Err(e) => self.jobs_error.set(Some(e)),
            }
        });
    }

    /// Loads a job: draws it when finished, else follows its events; `form`, when given, is
    /// filled in with the job's problem.
    fn load(self, id: String, form: Option<RwSignal<SizeForm>>) {
        leptos::task::spawn_local(async move {
            match browser::fetch("GET", &format!("/optimize/{id}"), None).await {
                Ok((200, body)) => match JobView::parse(&body) {
                    Ok(job) => {
                        if let Some((form, f)) = form.zip(SizeForm::from_request(&job.request)) {
                            form.set(f);
                        }
                        let snap = job.snapshot();
                        self.snapshot.set(Some(snap.clone()));
                        if snap.is_final() {
                            self.draw(&job);
                        } else {
                            self.follow(id);
                        }
                    }
                    Err(e) => self.error.set(Some(e)),
                },
                Ok((status, body)) => self.error.set(Some(browser::error_message(status, &body))),
                Err(e) => self.error.set(Some(e)),
            }
        });
    }

    fn draw(self, job: &JobView) {
        let arch = ArchId::parse(&job.arch).unwrap_or(ArchId::StrongCIsg);
        self.drawn.set(job.result.as_ref().map(|r| {
            Arc::new(Drawn {
                arch,
                heat: heatmap(r),
                pareto: pareto_plot(r),
                summary: summary(r),
                optimum: Pick::from(&r.optimum),
                baseline: r.baseline.as_ref().map(Pick::from),
            })
        }));
        if job.status == "failed" {
            self.error.set(job.error.clone());
        }
    }

    /// Follows a job's server-sent events until its final state, then loads its result.
    fn follow(self, id: String) {
        let url = format!("/optimize/{id}/events");
        let on_data = {
            let id = id.clone();
            move |data: String| {
                if let Ok(snap) = serde_json::from_str::<Snapshot>(&data) {
                    let done = snap.is_final();
                    self.snapshot.set(Some(snap));
                    if done {
                        self.stream.set_value(None);
                        self.load(id.clone(), None);
                        self.refresh_jobs();
                    }
                }
            }
        };
        let on_error = move || {
            // The stream ended or broke: ask once for the job's state.
            self.stream.set_value(None);
            self.load(id.clone(), None);
        };
        match EventStream::open(&url, &["progress", "status"], on_data, on_error) {
            Ok(s) => self.stream.set_value(Some(s)),
            Err(e) => self.error.set(Some(e)),
        }
    }
}

fn text_input(
    form: RwSignal<SizeForm>,
    testid: &'static str,
    label: &'static str,
    get: fn(&SizeForm) -> String,
    set: fn(&mut SizeForm, String),
) -> impl IntoView {
    let id = format!("size-{testid}");
    let for_id = id.clone();
    view! {
        <label class="mini" for=for_id>
            <span>{label}</span>
            <input
                id=id
                type="number"
                inputmode="decimal"
                data-testid=format!("size-{testid}")
                prop:value=move || form.with(get)
                on:input=move |ev| {
                    let v = event_target_value(&ev);
                    form.update(|f| set(f, v));
                }
            />
        </label>
    }
}

/// The Size section.
#[component]
pub fn Size(ctx: Ctx, active: Signal<bool>) -> impl IntoView {
    let initial_arch = ctx.config.with_untracked(|c| c.arch);
    let form = RwSignal::new(SizeForm::defaults(initial_arch));
    let form_errors: RwSignal<Vec<(String, String)>> = RwSignal::new(Vec::new());
    let st = SizeState {
        snapshot: RwSignal::new(None),
        drawn: RwSignal::new(None),
        error: RwSignal::new(None),
        jobs: RwSignal::new(Vec::new()),
        jobs_error: RwSignal::new(None),
        stream: StoredValue::new_local(None),
    };
    let started = StoredValue::new(false);
    Effect::new(move |_| {
        if active.get() && !started.get_value() {
            started.set_value(true);
            st.refresh_jobs();
            if let Some(id) = ctx.config.with_untracked(|c| c.job.clone()) {
                st.load(id, Some(form));
            }
        }
    });
    let running = move || {
        st.snapshot
            .with(|s| s.as_ref().is_some_and(|s| !s.is_final()))
    };
    let submit = move |_| {
        let f = form.get_untracked();
        // The mass explored travels with the job when it is the same architecture.
        let vehicle = ctx.config.with_untracked(|c| {
            (c.arch == f.arch)
                .then(|| c.overrides.get(&Param::Mass).copied())
                .flatten()
                .map(|m| serde_json::json!({ "mass_kg": m }))
        });
        let body = match f.request(vehicle) {
            Ok(b) => b,
            Err(errs) => {
                form_errors.set(errs);
                return;
            }
        };
        form_errors.set(Vec::new());
        st.error.set(None);
        st.drawn.set(None);
        st.snapshot.set(Some(Snapshot {
            status: "queued".into(),
            ..Default::default()
        }));
        leptos::task::spawn_local(async move {
            match browser::fetch("POST", "/optimize", Some(body.to_string())).await {
                Ok((200..=202, text)) => {
                    let id = serde_json::from_str::<serde_json::Value>(&text)
                        .ok()
                        .and_then(|v| v.get("id").and_then(|i| i.as_str()).map(str::to_string));
                    match id {
                        Some(id) => {
                            ctx.config.update(|c| c.job = Some(id.clone()));
                            st.follow(id);
                            st.refresh_jobs();
                        }
                        None => st.error.set(Some(format!("unexpected answer: {text}"))),
                    }
                }
                Ok((status, text)) => {
                    st.snapshot.set(None);
                    st.error.set(Some(browser::error_message(status, &text)));
                }
                Err(e) => {
                    st.snapshot.set(None);
                    st.error.set(Some(e));
                }
            }
        });
    };
    let cancel = move |_| {
        if let Some(id) = ctx.config.with_untracked(|c| c.job.clone()) {
            leptos::task::spawn_local(async move {
                match browser::fetch("DELETE", &format!("/optimize/{id}"), None).await {
                    Ok((200 | 202, _)) => {}
                    Ok((status, body)) => st.error.set(Some(browser::error_message(status, &body))),
                    Err(e) => st.error.set(Some(e)),
                }
            });
        }
    };
    let field_error = move |name: &'static str| {
        move || {
            form_errors.with(|e| {
                let msgs: Vec<String> = e
                    .iter()
                    .filter(|(f, _)| f == name)
                    .map(|(_, m)| m.clone())
                    .collect();
                (!msgs.is_empty()).then(|| view! { <p class="field-error">{msgs.join("; ")}</p> })
            })
        }
    };
    view! {
        <div class="size">
            <aside class="controls card" aria-label="Sizing problem">
                <h2>"Sizing problem"</h2>
                <p class="explain">{explain::SIZING}</p>
                <div class="field">
                    <label for="size-arch">"Architecture"</label>
                    <select
                        id="size-arch"
                        data-testid="size-arch"
                        on:change=move |ev| {
                            if let Ok(a) = ArchId::parse(&event_target_value(&ev)) {
                                form.set(SizeForm::defaults(a));
                            }
                        }
                    >
                        {sizable()
                            .into_iter()
                            .map(|a| view! {
                                <option value=a.as_str() selected=move || form.with(|f| f.arch == a)>{a.name()}</option>
                            })
                            .collect_view()}
                    </select>
                </div>
                <fieldset>
                    <legend>"Rated torque, N·m"</legend>
                    <div class="pair">
                        {text_input(form, "torque-min", "from", |f| f.torque[0].clone(), |f, v| f.torque[0] = v)}
                        {text_input(form, "torque-max", "to", |f| f.torque[1].clone(), |f, v| f.torque[1] = v)}
                        {text_input(form, "grid-torque", "points", |f| f.grid[0].clone(), |f, v| f.grid[0] = v)}
                    </div>
                    {field_error("torque")}
                </fieldset>
                <fieldset>
                    <legend>"Rated speed, rpm"</legend>
                    <div class="pair">
                        {text_input(form, "speed-min", "from", |f| f.speed[0].clone(), |f, v| f.speed[0] = v)}
                        {text_input(form, "speed-max", "to", |f| f.speed[1].clone(), |f, v| f.speed[1] = v)}
                        {text_input(form, "grid-speed", "points", |f| f.grid[1].clone(), |f, v| f.grid[1] = v)}
                    </div>
                    {field_error("speed")}
                    {field_error("grid")}
                </fieldset>
                <fieldset>
                    <legend>"Constraints (the paper's eqs. 11–13)"</legend>
                    {move || {
                        form.with(|f| f.constraints.clone())
                            .into_iter()
                            .enumerate()
                            .map(|(k, c)| {
                                let cid = format!("size-c-{}", c.key);
                                let sign = if c.kind == "max" { "≤" } else { "≥" };
                                view! {
                                    <div class="constraint">
                                        <input
                                            type="checkbox"
                                            id=cid.clone()
                                            data-testid=format!("size-use-{}", c.key)
                                            prop:checked=c.enabled
                                            on:change=move |ev| {
                                                let on = event_target_checked(&ev);
                                                form.update(|f| f.constraints[k].enabled = on);
                                            }
                                        />
                                        <label for=cid>{c.label} " " {sign}</label>
                                        <input
                                            type="number"
                                            inputmode="decimal"
                                            aria-label=format!("{} bound", c.label)
                                            prop:value=c.value.clone()
                                            disabled=!c.enabled
                                            on:change=move |ev| {
                                                let v = event_target_value(&ev);
                                                form.update(|f| f.constraints[k].value = v);
                                            }
                                        />
                                        <span class="unit">{c.unit}</span>
                                    </div>
                                }
                            })
                            .collect_view()
                    }}
                </fieldset>
                <div class="field inline">
                    <label for="size-method">"Method"</label>
                    <select
                        id="size-method"
                        data-testid="size-method"
                        on:change=move |ev| {
                            let v = event_target_value(&ev);
                            form.update(|f| f.method = v);
                        }
                    >
                        <option value="grid+refine" selected=move || form.with(|f| f.method == "grid+refine")>"Grid, then Nelder–Mead"</option>
                        <option value="grid" selected=move || form.with(|f| f.method == "grid")>"Grid only"</option>
                    </select>
                </div>
                <div class="field inline">
                    <label for="size-objective">"Objective"</label>
                    <select
                        id="size-objective"
                        on:change=move |ev| {
                            let v = event_target_value(&ev);
                            form.update(|f| f.objective = v);
                        }
                    >
                        <option value="mean-soc">"Urban mpg, mean of 3 SOCs"</option>
                        <option value="charge-sustaining">"Urban mpg, charge-sustaining"</option>
                    </select>
                </div>
                <div class="field inline">
                    {text_input(form, "mass-per-kw", "Extra mass, kg per kW", |f| f.mass_kg_per_kw.clone(), |f, v| f.mass_kg_per_kw = v)}
                </div>
                {field_error("mass_kg_per_kw")}
                <fieldset>
                    <legend>"Pareto search (NSGA-II)"</legend>
                    <div class="pair">
                        {text_input(form, "pareto-population", "designs / generation", |f| f.pareto[0].clone(), |f, v| f.pareto[0] = v)}
                        {text_input(form, "pareto-generations", "generations (0: off)", |f| f.pareto[1].clone(), |f, v| f.pareto[1] = v)}
                        {text_input(form, "pareto-seed", "seed", |f| f.pareto[2].clone(), |f, v| f.pareto[2] = v)}
                    </div>
                    {field_error("pareto.population")}
                    {field_error("pareto.generations")}
                    {field_error("pareto.seed")}
                </fieldset>
                <Show when=move || form.with(|f| f.arch.is_evt())>
                    <div class="field inline">
                        <input
                            type="checkbox"
                            id="size-generator-follows"
                            data-testid="size-generator-follows"
                            prop:checked=move || form.with(|f| f.generator_follows_motor)
                            on:change=move |ev| {
                                let on = event_target_checked(&ev);
                                form.update(|f| f.generator_follows_motor = on);
                            }
                        />
                        <label for="size-generator-follows">"Size MG1 with MG2 (one machine design, as in the paper)"</label>
                    </div>
                </Show>
                <div class="actions">
                    <button class="button primary" data-testid="size-run" disabled=running on:click=submit>
                        "Run on the server"
                    </button>
                    <button class="button" data-testid="size-cancel" disabled=move || !running() on:click=cancel>
                        "Cancel"
                    </button>
                </div>
            </aside>
            <div class="results">
                <div class="card">
                    <div class="card-head">
                        <h2>"Job"</h2>
                        <span class="muted small">{move || ctx.config.with(|c| c.job.clone()).unwrap_or_else(|| "none yet".into())}</span>
                    </div>
                    {move || st.snapshot.get().map(|s| {
                        let pct = 100.0 * s.progress.fraction();
                        let pct = if s.status == "done" { 100.0 } else { pct };
                        view! {
                            <div
                                class="progress"
                                role="progressbar"
                                aria-valuemin="0"
                                aria-valuemax="100"
                                aria-valuenow=format!("{pct:.0}")
                                data-testid="size-progress"
                                data-status=s.status.clone()
                            >
                                <div class="bar" style:width=format!("{pct:.1}%")></div>
                            </div>
                            <p class="muted" data-testid="size-status">{s.text()}</p>
                        }
                    })}
                    {move || st.error.get().map(|e| view! { <p class="banner error" role="alert" data-testid="size-error">{e}</p> })}
                </div>
                {move || st.drawn.get().map(|d| {
                    let arch = d.arch;
                    let d1 = d.clone();
                    let d2 = d.clone();
                    view! {
                        <div class="card">
                            <dl class="facts" data-testid="size-summary">
                                {d.summary.iter().cloned().map(|(l, v)| view! { <div><dt>{l}</dt><dd>{v}</dd></div> }).collect_view()}
                            </dl>
                            <div class="actions spaced">
                                <button
                                    class="button primary small"
                                    data-testid="size-explore-optimum"
                                    on:click={
                                        let o = d.optimum;
                                        move |_| ctx.load_design(arch, Some(o))
                                    }
                                >
                                    "Explore the optimum →"
                                </button>
                                {d.baseline.map(|b| view! {
                                    <button class="button small" on:click=move |_| ctx.load_design(arch, Some(b))>
                                        "Explore the baseline →"
                                    </button>
                                })}
                            </div>
                        </div>
                        <div class="card">
                            {d.heat.as_ref().map(|h| {
                                let svg = Arc::new(h.svg.clone());
                                let (ox, oy) = h.optimum_fraction();
                                view! {
                                    <div
                                        class="clickable"
                                        data-testid="heatmap"
                                        data-optimum=format!("{ox:.4},{oy:.4}")
                                        on:click=move |ev: web_sys::MouseEvent| {
                                            if let Some((fx, fy)) = click_fraction(&ev) {
                                                if let Some(p) = d1.heat.as_ref().and_then(|h| h.pick(fx, fy)) {
                                                    ctx.load_design(arch, Some(p));
                                                }
                                            }
                                        }
                                    >
                                        <Figure title="fuel-economy surface" file="hevlab-sizing-surface".to_string() svg=svg explain="Click a design to load it into Explore." />
                                    </div>
                                }
                            })}
                        </div>
                        <div class="card">
                            {d.pareto.as_ref().map(|p| {
                                let svg = Arc::new(p.svg.clone());
                                view! {
                                    <div
                                        class="clickable"
                                        data-testid="pareto"
                                        on:click=move |ev: web_sys::MouseEvent| {
                                            if let Some((fx, fy)) = click_fraction(&ev) {
                                                if let Some(p) = d2.pareto.as_ref().and_then(|h| h.pick(fx, fy)) {
                                                    ctx.load_design(arch, Some(p));
                                                }
                                            }
                                        }
                                    >
                                        <Figure title="Pareto front" file="hevlab-pareto".to_string() svg=svg explain=explain::PARETO />
                                    </div>
                                }
                            })}
                        </div>
                    }
                })}
                <div class="card">
                    <div class="card-head">
                        <h2>"Past jobs"</h2>
                        <button class="button small" on:click=move |_| st.refresh_jobs()>"Refresh"</button>
                    </div>
                    {move || st.jobs_error.get().map(|e| view! { <p class="banner error">{e}</p> })}
                    <ul class="jobs" data-testid="size-jobs">
                        {move || {
                            let current = ctx.config.with(|c| c.job.clone());
                            let lines = st.jobs.get();
                            if lines.is_empty() {
                                return view! { <li class="muted">"No jobs yet."</li> }.into_any();
                            }
                            lines
                                .into_iter()
                                .map(|j| {
                                    let id = j.id.clone();
                                    let selected = current.as_deref() == Some(j.id.as_str());
                                    view! {
                                        <li class:selected=selected>
                                            <button
                                                class="job"
                                                data-testid="size-job"
                                                on:click=move |_| {
                                                    ctx.config.update(|c| c.job = Some(id.clone()));
                                                    st.drawn.set(None);
                                                    st.error.set(None);
                                                    st.load(id.clone(), Some(form));
                                                }
                                            >
                                                <span class=format!("status {}", j.status)>{j.status.clone()}</span>
                                                <span class="job-arch">{j.arch.clone()}</span>
                                                <span class="job-when muted">{j.when.clone()}</span>
                                                <span class="job-outcome">{j.outcome.clone()}</span>
                                            </button>
                                        </li>
                                    }
                                })
                                .collect_view()
                                .into_any()
                        }}
                    </ul>
                </div>
            </div>
        </div>
    }
}

/// Where a click landed on the figure's SVG, as fractions of its box.
fn click_fraction(ev: &web_sys::MouseEvent) -> Option<(f64, f64)> {
    let target = ev.target()?.dyn_into::<web_sys::Element>().ok()?;
    let svg = target.closest("svg").ok()??;
    let r = svg.get_bounding_client_rect();
    if r.width() <= 0.0 || r.height() <= 0.0 {
        return None;
    }
    Some((
        (ev.client_x() as f64 - r.left()) / r.width(),
        (ev.client_y() as f64 - r.top()) / r.height(),
    ))
}
