// Stream tickets (server/http/stream_tickets.hpp): single use, a lifetime measured on
// a clock the test turns, the caller's own identity; and through a live server, the
// only thing besides the Authorization header that opens an event stream.
#include <regex>

#include "http/stream_tickets.hpp"
#include "live_server.hpp"

using namespace peridyn::test;
using nlohmann::json;
using peridyn::server::StreamTickets;

namespace {

// A clock that moves only when the test says so.
struct TurnedClock {
    StreamTickets::Clock::time_point now{std::chrono::hours(1)};
    StreamTickets::Now reader() {
        return [this] { return now; };
    }
};

}  // namespace

TEST(StreamTickets, ATicketIsRedeemedOnceForTheTokenItWasIssuedUnder) {
    TurnedClock clock;
    StreamTickets tickets(std::chrono::seconds(30), 100, clock.reader());
    auto alice = tickets.issue("alice-token-sha256");
    auto bob = tickets.issue("bob-token-sha256");
    EXPECT_EQ(alice.expires_in, std::chrono::seconds(30));
    EXPECT_TRUE(std::regex_match(alice.ticket, std::regex("[0-9a-f]{64}"))) << alice.ticket;
    EXPECT_NE(alice.ticket, bob.ticket);
    EXPECT_EQ(tickets.redeem(bob.ticket), "bob-token-sha256");
    EXPECT_EQ(tickets.redeem(alice.ticket), "alice-token-sha256");
    EXPECT_EQ(tickets.redeem(alice.ticket), std::nullopt) << "spent";
    EXPECT_EQ(tickets.redeem(bob.ticket), std::nullopt) << "spent";
    EXPECT_EQ(tickets.redeem("alice-token-sha256"), std::nullopt) << "a token hash is no ticket";
    EXPECT_EQ(tickets.redeem(""), std::nullopt);
    EXPECT_EQ(tickets.outstanding(), 0u);
}

TEST(StreamTickets, ATicketExpiresAfterItsLifetimeOnTheInjectedClock) {
    TurnedClock clock;
    StreamTickets tickets(std::chrono::seconds(30), 100, clock.reader());
    auto early = tickets.issue("h");
    auto late = tickets.issue("h");
    clock.now += std::chrono::milliseconds(29'999);
    EXPECT_EQ(tickets.redeem(early.ticket), "h") << "still inside its 30 s";
    clock.now += std::chrono::milliseconds(1);
    EXPECT_EQ(tickets.redeem(late.ticket), std::nullopt) << "30 s after it was issued";
    // Expired tickets are forgotten, not kept until someone presents them.
    tickets.issue("h");
    EXPECT_EQ(tickets.outstanding(), 1u);
    clock.now += std::chrono::seconds(30);
    EXPECT_EQ(tickets.outstanding(), 0u);
}

TEST(StreamTickets, IssuingStopsAtTheLimitOfOutstandingTicketsUntilSomeExpire) {
    TurnedClock clock;
    StreamTickets tickets(std::chrono::seconds(30), 2, clock.reader());
    tickets.issue("h");
    auto second = tickets.issue("h");
    try {
        tickets.issue("h");
        ADD_FAILURE() << "a third outstanding ticket was issued";
    } catch (const StreamTickets::TooMany& e) {
        EXPECT_NE(std::string(e.what()).find("2 stream tickets are outstanding (at most 2)"),
                  std::string::npos)
            << e.what();
    }
    EXPECT_TRUE(tickets.redeem(second.ticket));
    EXPECT_NO_THROW(tickets.issue("h")) << "a spent ticket no longer counts";
    clock.now += std::chrono::seconds(30);
    EXPECT_NO_THROW(tickets.issue("h"));
    EXPECT_NO_THROW(tickets.issue("h"));
}

namespace {

class StreamTicketRoutes : public LiveServer {
protected:
    static void SetUpTestSuite() { start_server({"--workers", "1", "--threads", "1"}); }
    static std::string ticket_for(const Client& client) {
        auto r = client.post("/api/v1/stream-tickets", json::object());
        EXPECT_EQ(r.status, 201) << r.body;
        return r.status == 201 ? r.json()["ticket"].get<std::string>() : "";
    }
    static std::string detail_of(const HttpResult& r) {
        return r.json().value("detail", std::string());
    }
};

}  // namespace

TEST_F(StreamTicketRoutes, AnAuthenticatedPostGetsATicketThatOpensOneStream) {
    auto r = alice().post("/api/v1/stream-tickets", json::object());
    ASSERT_EQ(r.status, 201) << r.body;
    EXPECT_EQ(r.json()["expires_in"], 30);
    EXPECT_EQ(r.header("cache-control"), "no-store");
    const std::string ticket = r.json()["ticket"];
    {
        SseClient stream(server->port(), "/api/v1/events?ticket=" + ticket);
        EXPECT_EQ(stream.status(), 200);
        EXPECT_EQ(stream.content_type().rfind("text/event-stream", 0), 0u) << stream.content_type();
    }
    auto again = anonymous().get("/api/v1/events?ticket=" + ticket);
    EXPECT_EQ(again.status, 401);
    EXPECT_NE(detail_of(again).find("unknown, spent or expired stream ticket"), std::string::npos)
        << again.body;
    EXPECT_EQ(anonymous().post("/api/v1/stream-tickets", json::object()).status, 401);
}

TEST_F(StreamTicketRoutes, ATicketIsNoBearerTokenAndOpensOnlyAStream) {
    auto submitted = alice().post("/api/v1/jobs", {{"case", test_case("quick")}});
    ASSERT_EQ(submitted.status, 202) << submitted.body;
    const std::string events =
        "/api/v1/jobs/" + std::to_string(submitted.json()["id"].get<std::int64_t>()) + "/events";
    {
        SseClient own(server->port(), events + "?ticket=" + ticket_for(alice()));
        EXPECT_EQ(own.status(), 200);
    }
    // Not a bearer token, not accepted on other routes, and it buys no other ticket.
    const auto ticket = ticket_for(alice());
    EXPECT_EQ(as(ticket).get("/api/v1/me").status, 401);
    EXPECT_EQ(anonymous().get("/api/v1/me?ticket=" + ticket).status, 401);
    EXPECT_EQ(anonymous().post("/api/v1/stream-tickets?ticket=" + ticket, json::object()).status,
              401);
    // None of those spent it.
    SseClient stream(server->port(), "/api/v1/events?ticket=" + ticket);
    EXPECT_EQ(stream.status(), 200);
}

TEST_F(StreamTicketRoutes, ATokenInTheQueryIsRefusedNamingTheWayThatWorks) {
    auto r = anonymous().get("/api/v1/events?access_token=" + alice_token);
    EXPECT_EQ(r.status, 401);
    EXPECT_NE(detail_of(r).find("?access_token= is not accepted"), std::string::npos) << r.body;
    EXPECT_NE(detail_of(r).find("POST /api/v1/stream-tickets"), std::string::npos) << r.body;
    // Scripts keep the header.
    SseClient stream(server->port(), "/api/v1/events",
                     {{"Authorization", "Bearer " + alice_token}});
    EXPECT_EQ(stream.status(), 200);
}

// A ticket is its user's: revoking carol's token voids carol's ticket and no one else's.
TEST_F(StreamTicketRoutes, RevokingTheTokenVoidsTheTicketsIssuedUnderItAndNoOthers) {
    const auto carol_token = add_token(db, "carol");
    const auto carols = ticket_for(as(carol_token));
    const auto alices = ticket_for(alice());
    std::string out;
    ASSERT_EQ(run_peridynd({"token", "revoke", "carol", "--db", db.string()}, &out), 0) << out;
    auto refused = anonymous().get("/api/v1/events?ticket=" + carols);
    EXPECT_EQ(refused.status, 401);
    EXPECT_NE(detail_of(refused).find("unknown or revoked token"), std::string::npos)
        << refused.body;
    SseClient stream(server->port(), "/api/v1/events?ticket=" + alices);
    EXPECT_EQ(stream.status(), 200);
}
