// /docs: Swagger UI from the package's own copy. The OpenAPI document and every "Try it out" request
// carry the token the console keeps in this browser (the same localStorage key as the console's).
const token = localStorage.getItem("linkkb-console-token") || "";
window.ui = SwaggerUIBundle({
  url: "/openapi.json",
  dom_id: "#swagger-ui",
  deepLinking: true,
  requestInterceptor: (request) => {
    if (token) request.headers["Authorization"] = `Bearer ${token}`;
    return request;
  },
  onComplete: () => document.body.setAttribute("data-loaded", "yes"),
});
