"""The local web app of ``parkplan serve``: its JSON API (:mod:`parkplan.web.api`) and server
(:mod:`parkplan.web.server`)."""
